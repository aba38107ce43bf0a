"""Serve a :class:`~mbd.repair.process_control.ProcessControl` as Zenoh queryables.

Stopping and starting block for seconds, and Zenoh callbacks must not block, so
requests go through :class:`robot.rpc.RequestServer`: the callbacks only check the
size and enqueue into a bounded queue (full: refused at once with an error), and a
worker answers each request in the order it came, in its own ``try``, so that no
request can end it (see :mod:`robot.launcher.protocol`).

Two lanes, each with one worker: the operations that change processes (``start``,
``stop``, ``wait_ready``, ``restart``; at most :data:`CONTROL_QUEUE` queued) and the
read-only ones (``components``, ``status``; at most :data:`READ_QUEUE` queued), so
that a flood of status requests neither delays nor starves a repair.
"""

from __future__ import annotations

from typing import Any

import zenoh

from mbd.repair.process_control import ProcessControl
from robot.launcher.protocol import OPERATIONS, PREFIX, READ_OPERATIONS, status_to_json
from robot.rpc import BadRequest, Handler, RequestServer, get_float, get_names, get_str

__all__ = ["ProcessControlServer", "CONTROL_QUEUE", "READ_QUEUE", "MAX_WAIT"]

#: Requests that change processes queued before new ones are refused.
CONTROL_QUEUE = 32
#: Read-only requests queued before new ones are refused.
READ_QUEUE = 32
#: Longest wait a request may ask of the launcher (``timeout`` of stop, wait_ready, restart; seconds).
MAX_WAIT = 300.0


class ProcessControlServer:
    """Answers ``robot/launcher/<operation>`` queries with ``control``; :meth:`close` to stop."""

    def __init__(self, session: zenoh.Session, control: ProcessControl, prefix: str = PREFIX) -> None:
        self.control = control
        self._control_lane = RequestServer(session, "launcher", capacity=CONTROL_QUEUE)
        self._read_lane = RequestServer(session, "launcher-read", capacity=READ_QUEUE)
        for op in OPERATIONS:
            lane = self._read_lane if op in READ_OPERATIONS else self._control_lane
            lane.route(f"{prefix}/{op}", self._handler(op))

    def _handler(self, op: str) -> Handler:
        def answer(request: dict[str, Any]) -> dict[str, Any]:
            return self.handle(op, request)

        return answer

    def close(self) -> None:
        self._read_lane.close()
        self._control_lane.close()

    def handle(self, op: str, request: dict[str, Any]) -> dict[str, Any]:
        control = self.control
        if op == "components":
            return {"components": list(control.components())}
        if op == "status":
            if "component" in request:
                return status_to_json(control.status(get_str(request, "component")))
            return {"statuses": [status_to_json(control.status(c)) for c in control.components()]}
        if op == "restart":
            stop = get_names(request, "stop")
            start = get_names(request, "start")
            timeout = get_float(request, "timeout", 10.0, 0.0, MAX_WAIT)
            for name in stop:
                control.stop(name)
            for name in start:
                control.start(name)
                control.wait_ready(name, timeout)
            names = stop + [n for n in start if n not in stop]
            return {"statuses": [status_to_json(control.status(n)) for n in names]}
        component = get_str(request, "component", "")
        if op == "start":
            return status_to_json(control.start(component))
        if op == "stop":
            timeout = get_float(request, "timeout", None, 0.0, MAX_WAIT)
            return status_to_json(control.stop(component, timeout))
        if op == "wait_ready":
            return {"ready": control.wait_ready(component, get_float(request, "timeout", 10.0, 0.0, MAX_WAIT))}
        raise BadRequest(f"unknown launcher operation {op!r}")
