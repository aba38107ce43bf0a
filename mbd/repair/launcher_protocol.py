"""The launcher's Zenoh protocol: a :class:`~mbd.repair.process_control.ProcessControl` as queryables.

Queryables under a prefix (``robot/launcher`` by default); every request and
answer is one JSON object (docs/repair.md, "The launcher protocol"):

============== ======================================= ==========================================
operation      request                                 answer
============== ======================================= ==========================================
``components`` ``{}``                                  ``{"components": [...]}``
``status``     ``{"component": X}`` or ``{}``          a status, or ``{"statuses": [...]}``
``ready_timeout`` ``{"component": X}``                 ``{"ready_timeout": S}``
``start``      ``{"component": X}``                    a status
``stop``       ``{"component": X, "timeout": S?}``     a status (``timeout`` absent: its own)
``wait_ready`` ``{"component": X, "timeout": S}``      ``{"ready": true|false}``
``mark_failed`` ``{"component": X, "detail": "..."}``  ``{"ok": true}``
============== ======================================= ==========================================

A ``stop`` request may name several components, ``{"components": [X, ...], "timeouts":
[S | null, ...]}`` (timeouts optional): they are stopped together (SIGTERM to all, then
each waited for) and the answer is ``{"statuses": [...]}`` in the same order.

A status is ``{"component", "state", "pids", "expected", "exit_code",
"detail", "started_at"}`` (:class:`~mbd.repair.process_control.ComponentStatus`).
A request that is not one of these (over :data:`MAX_REQUEST_BYTES`, nested deeper
than :data:`MAX_DEPTH`, not an object, an unknown component, a timeout that is not
a finite number in ``[0, MAX_TIMEOUT]``) is answered ``{"error": "..."}``, and so
is one the launcher is too busy to queue; the checks before a request is parsed
are :func:`mbd.rpc.parse_request`'s.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, Mapping

from mbd.errors import LauncherError, UsageError
from mbd.repair.process_control import ComponentStatus, ProcessState

__all__ = [
    "MAX_DEPTH",
    "MAX_REQUEST_BYTES",
    "MAX_TIMEOUT",
    "OPERATIONS",
    "PREFIX",
    "WORKER_OPERATIONS",
    "check_timeout",
    "status_from_json",
    "status_to_json",
]

PREFIX = "robot/launcher"
#: Every operation, one queryable each.
OPERATIONS = ("components", "status", "ready_timeout", "start", "stop", "wait_ready", "mark_failed")
#: The operations that change or wait for processes: carried out one at a time, in order.
WORKER_OPERATIONS = frozenset({"start", "stop", "wait_ready", "mark_failed"})
#: A request bigger than this is refused unread.
MAX_REQUEST_BYTES = 4096
#: A request nested deeper than this is refused unread.
MAX_DEPTH = 4
#: The longest timeout a request may ask for (seconds).
MAX_TIMEOUT = 600.0
_MAX_DETAIL = 1000


def status_to_json(status: ComponentStatus) -> dict[str, Any]:
    data = asdict(status)
    data["state"] = status.state.value
    data["pids"] = list(status.pids)
    return data


def _int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise LauncherError(f"launcher answer: {what} is not a whole number")
    return value


def status_from_json(data: Mapping[str, Any]) -> ComponentStatus:
    """A status from its JSON object; :class:`~mbd.errors.LauncherError` when it is not one."""
    try:
        try:
            state = ProcessState(data["state"])
        except ValueError:
            raise LauncherError(f"launcher answer: unknown state {str(data['state'])[:40]!r}") from None
        started = data.get("started_at")
        if started is not None and (isinstance(started, bool) or not isinstance(started, (int, float))):
            raise LauncherError("launcher answer: started_at is not a number")
        code = data.get("exit_code")
        return ComponentStatus(
            component=str(data["component"]),
            state=state,
            pids=tuple(_int(p, "a pid") for p in data.get("pids", ())),
            expected=_int(data.get("expected", 1), "expected"),
            exit_code=None if code is None else _int(code, "exit_code"),
            detail=str(data.get("detail", ""))[:_MAX_DETAIL],
            started_at=None if started is None else float(started),
        )
    except (KeyError, TypeError) as error:
        raise LauncherError(f"launcher answer is not a status: {error}") from None


def check_timeout(value: Any, what: str = "timeout") -> float:
    """A finite number of seconds in ``[0, MAX_TIMEOUT]``; :class:`~mbd.errors.UsageError` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UsageError(f"{what} must be a finite number of seconds, not {str(value)[:40]!r}")
    if not 0 <= value <= MAX_TIMEOUT:
        raise UsageError(f"{what} must be between 0 and {MAX_TIMEOUT:g} s, not {value:g}")
    return float(value)
