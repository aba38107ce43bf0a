"""mbd subpackage."""
