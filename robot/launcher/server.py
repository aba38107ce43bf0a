"""Serve a :class:`~mbd.repair.process_control.ProcessControl` as Zenoh queryables.

Stopping and starting block for seconds, and Zenoh callbacks must not block, so
the callbacks only enqueue; one worker thread carries the requests out in the
order they came and answers each query when done (see :mod:`robot.launcher.protocol`).
"""

from __future__ import annotations

import json
import queue
import threading
from typing import Any, Callable

import zenoh

from mbd.errors import MbdError
from mbd.repair.process_control import ProcessControl
from robot.launcher.protocol import OPERATIONS, PREFIX, status_to_json

__all__ = ["ProcessControlServer"]


class ProcessControlServer:
    """Answers ``robot/launcher/<operation>`` queries with ``control``; :meth:`close` to stop."""

    def __init__(self, session: zenoh.Session, control: ProcessControl, prefix: str = PREFIX) -> None:
        self.control = control
        self._requests: queue.SimpleQueue[tuple[str, zenoh.Query] | None] = queue.SimpleQueue()
        self._queryables = [session.declare_queryable(f"{prefix}/{op}", self._enqueue(op)) for op in OPERATIONS]
        self._worker = threading.Thread(target=self._work, name="launcher-server", daemon=True)
        self._worker.start()

    def _enqueue(self, op: str) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            self._requests.put((op, query))

        return on_query

    def close(self) -> None:
        for queryable in self._queryables:
            queryable.undeclare()  # type: ignore[no-untyped-call]
        self._requests.put(None)
        self._worker.join(timeout=5)

    def _work(self) -> None:
        while True:
            item = self._requests.get()
            if item is None:
                return
            op, query = item
            try:
                request = json.loads(query.payload.to_bytes()) if query.payload else {}
                answer = self.handle(op, request)
            except (MbdError, ValueError, KeyError, TypeError) as error:
                answer = {"error": str(error)}
            try:
                query.reply(query.key_expr, json.dumps(answer))
            finally:
                query.drop()  # type: ignore[no-untyped-call]

    def handle(self, op: str, request: dict[str, Any]) -> dict[str, Any]:
        control = self.control
        if op == "components":
            return {"components": list(control.components())}
        if op == "status":
            if "component" in request:
                return status_to_json(control.status(str(request["component"])))
            return {"statuses": [status_to_json(control.status(c)) for c in control.components()]}
        component = str(request.get("component", ""))
        if op == "start":
            return status_to_json(control.start(component))
        if op == "stop":
            timeout = request.get("timeout")
            return status_to_json(control.stop(component, None if timeout is None else float(timeout)))
        if op == "wait_ready":
            return {"ready": control.wait_ready(component, float(request.get("timeout", 10.0)))}
        if op == "restart":
            for name in request.get("stop", []):
                control.stop(str(name))
            for name in request.get("start", []):
                control.start(str(name))
                control.wait_ready(str(name), float(request.get("timeout", 10.0)))
            names = list(request.get("stop", [])) + [n for n in request.get("start", []) if n not in request.get("stop", [])]
            return {"statuses": [status_to_json(control.status(str(n))) for n in names]}
        raise KeyError(f"unknown launcher operation {op!r}")
