"""Inject faults into a running stack, from tests (:func:`inject`) and from ``mbd inject``.

Software faults (seed Section 6.5, and the stopped and spawned processes beyond it):

* ``kill``: SIGKILL to the component's processes (a crash);
* ``sigstop`` / ``sigcont``: suspend / resume them;
* ``deadlock``: the service takes its own work lock and never gives it back
  (the process lives, its work stops; ``robot/<component>/@fault``);
* ``spawn``: the component runs ``count`` processes instead of one.

Hardware and environment faults (seed Section 7.3), switched in the simulator
(``robot/sim/@fault``): ``encoder-hang`` (target ``w``, or one wheel ``w0``..``w3``),
``dead-motor`` (``m`` or ``m0``..``m3``), ``blocked`` and ``carried`` (``env``),
and ``clear`` for all of them; ``on=False`` switches one off.
"""

from __future__ import annotations

import os
import signal
from typing import Any

import zenoh

from mbd.errors import StackUnavailableError, UsageError
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.keys import fault_key
from mbd.robot.sim.server import HARDWARE_FAULTS
from mbd.robot.transport import open_client
from mbd.rpc import BadRequest, RequestError, call

__all__ = ["SOFTWARE_FAULTS", "HARDWARE_FAULTS", "FAULT_KINDS", "inject"]

SOFTWARE_FAULTS = ("kill", "sigstop", "sigcont", "deadlock", "spawn")
FAULT_KINDS = SOFTWARE_FAULTS + tuple(HARDWARE_FAULTS) + ("clear",)
_SIGNALS = {"kill": signal.SIGKILL, "sigstop": signal.SIGSTOP, "sigcont": signal.SIGCONT}


def _ask(session: zenoh.Session, key: str, request: dict[str, Any], timeout: float) -> dict[str, Any]:
    try:
        return call(session, key, request, timeout)
    except RequestError as error:
        if not error.answered:
            raise StackUnavailableError(
                f"nothing answered on {key} within {timeout:g} s (is the stack running in simulation?)"
            ) from None
        raise UsageError(f"{key}: {error.message}") from None
    except BadRequest as error:
        raise UsageError(str(error)) from None


def inject(
    kind: str,
    target: str = "",
    *,
    session: zenoh.Session | None = None,
    endpoint: str | None = None,
    count: int = 2,
    on: bool = True,
    timeout: float = 3.0,
) -> dict[str, Any]:
    """Inject one fault; returns what the target answered.  Raises UsageError for a bad request."""
    if kind not in FAULT_KINDS:
        raise UsageError(f"unknown fault kind {kind!r} (known: {', '.join(FAULT_KINDS)})")
    own = session is None
    session = session or open_client(endpoint, role="operator")
    try:
        if kind in HARDWARE_FAULTS or kind == "clear":
            return _ask(session, fault_key("sim"), {"kind": kind, "target": target, "on": on}, timeout)
        if not target:
            raise UsageError(f"fault {kind} needs a target component")
        known = ZenohProcessControl(session, timeout=timeout).components()
        if target not in known:
            raise UsageError(f"{target!r} is not a component of the running stack (known: {', '.join(known)})")
        if kind in _SIGNALS:
            status = ZenohProcessControl(session, timeout=timeout).status(target)
            if not status.pids:
                raise UsageError(f"{target} runs no process ({status.state})")
            for pid in status.pids:
                try:
                    os.kill(pid, _SIGNALS[kind])
                except ProcessLookupError:
                    pass
            return {"ok": True, "component": target, "fault": kind, "pids": list(status.pids)}
        request: dict[str, Any] = {"kind": kind}
        if kind == "spawn":
            request["count"] = count
        return _ask(session, fault_key(target), request, timeout)
    finally:
        if own:
            session.close()
