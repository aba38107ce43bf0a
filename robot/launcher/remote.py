"""The launcher's client: :class:`mbd.repair.zenoh_control.ZenohProcessControl`, under its robot name."""

from mbd.repair.zenoh_control import ZenohProcessControl

__all__ = ["RemoteProcessControl"]

#: The process control over the launcher's queryables (``robot/launcher/*``).
RemoteProcessControl = ZenohProcessControl
