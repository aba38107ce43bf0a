"""A :class:`~mbd.repair.process_control.ProcessControl` that drives a launcher over Zenoh.

A supervisor in another process (or on another host) restarts the components
with it exactly as with a :class:`~mbd.repair.local_process.LocalProcessControl`:
the launcher serves the same protocol (:mod:`mbd.repair.launcher_protocol`,
:class:`~mbd.repair.zenoh_server.ProcessControlServer`).  It is also an
:class:`~mbd.repair.process_control.ActionControl`: a hardware action of kind
``query`` is a Zenoh query to the action's key over the same session.

A launcher that does not answer within the call's time raises
:class:`mbd.errors.StackUnavailableError`; one that answers an error (or an answer
that is not the protocol's) raises :class:`mbd.errors.LauncherError`: both are the
running system's failures (exit status 4), never bad input; a timeout given that is
not a finite positive number is a :class:`mbd.errors.UsageError`.  Every wait is finite and capped
(:data:`~mbd.repair.launcher_protocol.MAX_TIMEOUT`).
"""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

import zenoh

from mbd import rpc
from mbd.errors import LauncherError, RepairError, StackUnavailableError, UsageError
from mbd.repair.launcher_protocol import MAX_TIMEOUT, PREFIX, check_timeout, status_from_json
from mbd.repair.planner import RepairAction
from mbd.repair.process_control import ComponentStatus

__all__ = ["ZenohProcessControl", "ask"]

#: Added to a wait the launcher does itself (stop, wait_ready): the round trip.
_MARGIN = 5.0
#: An answer bigger than this is not read.
_MAX_ANSWER = 1 << 20


def ask(session: zenoh.Session, key: str, request: dict[str, Any], timeout: float) -> dict[str, Any]:
    """Send one JSON query to ``key`` and return the first JSON-object answer (:func:`mbd.rpc.ask`
    with the launcher's limits: a wait capped at :data:`MAX_TIMEOUT` plus the round trip).

    Raises :class:`~mbd.errors.UsageError` when ``timeout`` is not a positive finite number,
    :class:`~mbd.errors.StackUnavailableError` when nobody answers within ``timeout`` seconds
    (capped), :class:`~mbd.errors.LauncherError` when the answer is an error, is not a JSON
    object or is ``{"error": ...}``."""
    if not math.isfinite(timeout) or timeout <= 0:
        raise UsageError(f"a query timeout must be a positive finite number, not {timeout!r}")
    try:
        return rpc.ask(session, key, request, timeout, max_wait=MAX_TIMEOUT + _MARGIN, max_answer=_MAX_ANSWER)
    except rpc.RequestError as error:
        if not error.answered:
            raise StackUnavailableError(error.message) from None
        raise LauncherError(f"{key}: {error.message}") from None


class ZenohProcessControl:
    """Process control over a launcher's queryables (``<prefix>/<operation>``).

    ``timeout`` bounds every call that does not wait itself (components,
    status, start, mark_failed); stop and wait_ready are given their own wait
    plus a margin.
    """

    def __init__(self, session: zenoh.Session, prefix: str = PREFIX, timeout: float = 15.0) -> None:
        self.session = session
        self.prefix = prefix
        self.timeout = check_timeout(timeout)

    def _ask(self, op: str, request: dict[str, Any], timeout: float | None = None) -> dict[str, Any]:
        return ask(self.session, f"{self.prefix}/{op}", request, self.timeout if timeout is None else timeout)

    # -- ProcessControl --------------------------------------------------------

    def components(self) -> Sequence[str]:
        names = self._ask("components", {}).get("components")
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise LauncherError(f"{self.prefix}/components: the answer has no list of component names")
        return tuple(names)

    def status(self, component: str) -> ComponentStatus:
        return status_from_json(self._ask("status", {"component": component}))

    def statuses(self) -> Sequence[ComponentStatus]:
        found = self._ask("status", {}).get("statuses")
        if not isinstance(found, list):
            raise LauncherError(f"{self.prefix}/status: the answer has no list of statuses")
        return [status_from_json(s) for s in found if isinstance(s, dict)]

    def ready_timeout(self, component: str) -> float:
        answer = self._ask("ready_timeout", {"component": component}).get("ready_timeout")
        try:
            return check_timeout(answer, "ready_timeout")
        except UsageError as wrong:
            raise LauncherError(f"{self.prefix}/ready_timeout: {wrong.message}") from None

    def start(self, component: str) -> ComponentStatus:
        return status_from_json(self._ask("start", {"component": component}))

    def wait_ready(self, component: str, timeout: float) -> bool:
        wait = check_timeout(timeout)
        return self._ask("wait_ready", {"component": component, "timeout": wait}, wait + _MARGIN).get("ready") is True

    def stop(self, component: str, timeout: float | None = None) -> ComponentStatus:
        request: dict[str, Any] = {"component": component}
        if timeout is not None:
            request["timeout"] = check_timeout(timeout)
        # a stop may wait its timeout, then for SIGKILL to take (up to 5 s)
        wait = (self.timeout if timeout is None else timeout) + 5.0 + _MARGIN
        return status_from_json(self._ask("stop", request, wait))

    def stop_many(
        self, components: Sequence[str], timeouts: Sequence[float | None] | None = None
    ) -> list[ComponentStatus]:
        """Stop several components together (one ``stop`` request with ``components``); a
        launcher that knows only one component a request is asked for each in turn."""
        given = list(timeouts) if timeouts is not None else [None] * len(components)
        if len(given) != len(components):
            raise UsageError("stop_many: one timeout (or None) per component")
        checked = [None if t is None else check_timeout(t) for t in given]
        request: dict[str, Any] = {"components": list(components), "timeouts": checked}
        # the stops run together: the longest of their waits, then SIGKILL's
        wait = max((self.timeout if t is None else t) for t in checked) + 5.0 + _MARGIN if checked else self.timeout
        try:
            answer = self._ask("stop", request, wait)
        except LauncherError as error:
            if "unknown component" not in str(error):
                raise
            return [self.stop(name, t) for name, t in zip(components, checked)]  # an older launcher
        found = answer.get("statuses")
        if not isinstance(found, list) or len(found) != len(components):
            raise LauncherError(f"{self.prefix}/stop: the answer has no list of {len(components)} statuses")
        return [status_from_json(item) for item in found]

    def mark_failed(self, component: str, detail: str) -> None:
        self._ask("mark_failed", {"component": component, "detail": detail[:1000]})

    # -- ActionControl ---------------------------------------------------------

    def act(self, action: RepairAction, timeout: float) -> str:
        """Carry out a ``query`` action: ask its key with its payload; done when answered ``ok``."""
        if action.kind != "query":
            raise RepairError(f"action {action.action} of kind {action.kind} is not a query")
        try:
            request = json.loads(action.payload)
        except ValueError:
            raise RepairError(f"action {action.action}: its payload is not JSON") from None
        if not isinstance(request, dict):
            raise RepairError(f"action {action.action}: its payload is not a JSON object")
        answer = ask(self.session, action.key, request, timeout)
        if answer.get("ok") is not True:
            raise LauncherError(f"{action.key} answered {json.dumps(answer)[:200]}, not ok")
        return f"{action.key} answered ok"
