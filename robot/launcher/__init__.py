"""The robot stack's launcher (seed Section 6.5: "stops ... and restarts all stopped modules
according to their modeled dependencies").

:mod:`mbd.robot.launcher.stack` starts the hub, the simulator and every service of a
model's ``<launch>`` elements through :class:`mbd.repair.local_process.LocalProcessControl`;
:mod:`mbd.repair.zenoh_server` serves that process control as Zenoh queryables and
:class:`mbd.repair.zenoh_control.ZenohProcessControl` is the client that implements
:class:`mbd.repair.process_control.ProcessControl` over them; both live in
:mod:`mbd.repair` (``zenoh_server``, ``zenoh_control``, ``launcher_protocol``) so that
a supervisor speaks the protocol without importing ``robot``.
"""

__all__: list[str] = []
