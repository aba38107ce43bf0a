"""The live web view of a supervisor."""
