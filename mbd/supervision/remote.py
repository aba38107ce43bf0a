"""The supervisor's Zenoh side: its session to the stack and the launcher's process control.

The supervisor is a client of the stack's router (the launcher holds it), never
the router itself, so killing the supervisor leaves the stack running (seed
Chapter 6: a failure of the diagnosis system must not hurt the control system).
Sessions follow the security in force (:mod:`mbd.security`: plain TCP on
loopback only, TLS with authentication elsewhere) and present the
``supervisor`` identity (a robot's own ``supervisor-<robot>`` where the security
file has one), in the robot's namespace (``$MBD_NAMESPACE``); multicast scouting off.  The launcher is driven with
:class:`~mbd.repair.zenoh_control.ZenohProcessControl` (docs/repair.md); one that
does not answer is a :class:`~mbd.errors.StackUnavailableError`, one that answers an
error a :class:`~mbd.errors.LauncherError` (both the running system's failures).
"""

from __future__ import annotations

import json
from typing import Any

from mbd.errors import LauncherError, StackUnavailableError, UsageError
from mbd.security import session_config
from mbd.security.settings import SUPERVISOR

__all__ = ["DEFAULT_ENDPOINT", "LAUNCHER_PREFIX", "open_stack_session", "connect_launcher", "supervisor_healthy"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
LAUNCHER_PREFIX = "robot/launcher"


def open_stack_session(endpoint: str | None) -> Any:
    """A Zenoh client session to the stack's router on ``endpoint`` (None: an isolated peer)."""
    import zenoh

    if endpoint is None:
        config = session_config(role=SUPERVISOR)
    else:
        try:
            config = session_config(connect=[endpoint], role=SUPERVISOR, mode="client")
        except UsageError as refused:
            raise UsageError(f"--connect: {refused}") from None
    try:
        return zenoh.open(config)
    except zenoh.ZError:
        from mbd.security import resolve_security
        from mbd.security.reach import why_unlinked

        raise StackUnavailableError(f"no stack answers on {why_unlinked(str(endpoint), resolve_security())}") from None


def connect_launcher(session: Any, prefix: str = LAUNCHER_PREFIX, timeout: float = 5.0) -> Any:
    """The launcher's :class:`~mbd.repair.zenoh_control.ZenohProcessControl` once it answers;
    StackUnavailableError when it does not."""
    from mbd.repair.zenoh_control import ZenohProcessControl

    control = ZenohProcessControl(session, prefix=prefix)
    probe = ZenohProcessControl(session, prefix=prefix, timeout=timeout)
    try:
        probe.components()
    except LauncherError as error:
        raise StackUnavailableError(f"the stack's launcher does not answer: {error.message}") from None
    return control


def supervisor_healthy(session: Any, prefix: str = "robot/supervisor", timeout: float = 3.0) -> bool:
    """The verdict a running supervisor answers on ``<prefix>/health``; False when none answers."""
    try:
        for reply in session.get(f"{prefix}/health", timeout=timeout):
            if reply.ok is not None:
                return bool(json.loads(reply.ok.payload.to_bytes()).get("healthy"))
    except Exception:  # no supervisor, a closed session, a garbled answer: not healthy
        return False
    return False
