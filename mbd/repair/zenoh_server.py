"""Serve a :class:`~mbd.repair.process_control.ProcessControl` as Zenoh queryables (the launcher).

The protocol is :mod:`mbd.repair.launcher_protocol`.  Zenoh callbacks must not
block, so they only check the request and enqueue it:

- operations that change or wait for processes (``start``, ``stop``,
  ``wait_ready``, ``mark_failed``) go to one *worker* thread, which carries
  them out one at a time in the order they came (a repair's stops and starts
  must not interleave);
- read-only operations (``components``, ``status``, ``ready_timeout``) go to a
  *reader* thread of their own, so a status is answered while a stop waits;
- both queues are bounded (:data:`QUEUE_LIMIT`): a request that does not fit is
  answered ``{"error": "launcher busy"}`` at once, never queued without bound;
- a request is checked for size, depth and shape before it is parsed, and any
  exception while carrying one out is the answer ``{"error": ...}``: no single
  request stops a thread.
"""

from __future__ import annotations

import json
import queue
import threading
from typing import Any, Callable

import zenoh

from mbd.errors import MbdError
from mbd.repair.launcher_protocol import (
    OPERATIONS,
    PREFIX,
    WORKER_OPERATIONS,
    check_timeout,
    parse_request,
    status_to_json,
)
from mbd.repair.process_control import ProcessControl

__all__ = ["ProcessControlServer", "QUEUE_LIMIT"]

#: Requests waiting per thread; one more is answered "launcher busy".
QUEUE_LIMIT = 64

_Item = tuple[str, dict[str, Any], zenoh.Query]


class ProcessControlServer:
    """Answers ``<prefix>/<operation>`` queries with ``control``; :meth:`close` to stop."""

    def __init__(self, session: zenoh.Session, control: ProcessControl, prefix: str = PREFIX) -> None:
        self.control = control
        self.prefix = prefix
        self._worker_queue: queue.Queue[_Item | None] = queue.Queue(QUEUE_LIMIT)
        self._reader_queue: queue.Queue[_Item | None] = queue.Queue(QUEUE_LIMIT)
        self._threads = [
            threading.Thread(target=self._work, args=(self._worker_queue,), name="launcher-worker", daemon=True),
            threading.Thread(target=self._work, args=(self._reader_queue,), name="launcher-reader", daemon=True),
        ]
        for thread in self._threads:
            thread.start()
        self._queryables = [session.declare_queryable(f"{prefix}/{op}", self._enqueue(op)) for op in OPERATIONS]

    def __enter__(self) -> "ProcessControlServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _enqueue(self, op: str) -> Callable[[zenoh.Query], None]:
        target = self._worker_queue if op in WORKER_OPERATIONS else self._reader_queue

        def on_query(query: zenoh.Query) -> None:
            try:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                request = parse_request(payload)
            except MbdError as error:
                self._answer(query, {"error": str(error)})
                return
            try:
                target.put_nowait((op, request, query))
            except queue.Full:
                self._answer(query, {"error": "launcher busy: too many requests queued"})

        return on_query

    def close(self) -> None:
        """Stop answering; the threads end after the request they are carrying out."""
        for queryable in self._queryables:
            queryable.undeclare()  # type: ignore[no-untyped-call]
        self._queryables = []
        for q in (self._worker_queue, self._reader_queue):
            while True:  # drop what waits, answering nobody: the queries time out at their callers
                try:
                    item = q.get_nowait()
                except queue.Empty:
                    break
                if item is not None:
                    item[2].drop()  # type: ignore[no-untyped-call]
            q.put(None)
        for thread in self._threads:
            thread.join(timeout=5)

    @staticmethod
    def _answer(query: zenoh.Query, answer: dict[str, Any]) -> None:
        try:
            query.reply(query.key_expr, json.dumps(answer, allow_nan=False))
        except Exception:  # the caller went away, or the session closed
            pass
        finally:
            query.drop()  # type: ignore[no-untyped-call]

    def _work(self, requests: "queue.Queue[_Item | None]") -> None:
        while True:
            item = requests.get()
            if item is None:
                return
            op, request, query = item
            try:
                answer = self.handle(op, request)
            except MbdError as error:
                answer = {"error": str(error)}
            except Exception as error:  # any one request must not end the thread
                answer = {"error": f"{op} failed: {type(error).__name__}: {str(error)[:200]}"}
            self._answer(query, answer)

    def _component(self, request: dict[str, Any]) -> str:
        name = request.get("component")
        if not isinstance(name, str) or name not in self.control.components():
            raise MbdError(f"unknown component {str(name)[:80]!r}")
        return name

    def handle(self, op: str, request: dict[str, Any]) -> dict[str, Any]:
        """The answer to one request (raises :class:`MbdError` for a bad one)."""
        control = self.control
        if op == "components":
            return {"components": list(control.components())}
        if op == "status":
            if "component" not in request:
                return {"statuses": [status_to_json(s) for s in control.statuses()]}
            return status_to_json(control.status(self._component(request)))
        component = self._component(request)
        if op == "ready_timeout":
            return {"ready_timeout": control.ready_timeout(component)}
        if op == "start":
            return status_to_json(control.start(component))
        if op == "stop":
            timeout = request.get("timeout")
            return status_to_json(control.stop(component, None if timeout is None else check_timeout(timeout)))
        if op == "wait_ready":
            return {"ready": control.wait_ready(component, check_timeout(request.get("timeout", 10.0)))}
        if op == "mark_failed":
            detail = request.get("detail", "")
            control.mark_failed(component, str(detail)[:1000])
            return {"ok": True}
        raise MbdError(f"unknown launcher operation {op[:40]!r}")
