"""The launcher's server: :class:`mbd.repair.zenoh_server.ProcessControlServer` (bounded queues,
read-only operations off the worker, every request checked before it is parsed)."""

from mbd.repair.zenoh_server import ProcessControlServer

__all__ = ["ProcessControlServer"]
