"""Serve a :class:`~mbd.repair.process_control.ProcessControl` as Zenoh queryables (the launcher).

The protocol is :mod:`mbd.repair.launcher_protocol`; the serving is
:class:`mbd.rpc.RequestServer`'s (size and depth checked before a request is
parsed, one ``try`` per request, one error shape), in two lanes:

- operations that change or wait for processes (``start``, ``stop``,
  ``wait_ready``, ``mark_failed``) go to the *worker* lane, whose thread carries
  them out one at a time in the order they came (a repair's stops and starts
  must not interleave);
- read-only operations (``status``, ``ready_timeout``) go to a *reader* lane of
  their own, so a status is answered while a stop waits;
- ``components`` (a constant list: a supervisor asks it to know the launcher is
  there, :mod:`mbd.supervision.reachability`) has a lane of its own, so that a flood
  of status queries, each reading the process table, never delays it;
- ``identity`` (read-only) answers the stack's identity
  (:class:`~mbd.repair.stack.StackIdentity`) when the launcher gives one;
- both lanes are bounded (:data:`QUEUE_LIMIT`): a request that does not fit is
  answered ``{"error": "launcher is busy: ..."}`` at once, never queued without
  bound; a request is at most
  :data:`~mbd.repair.launcher_protocol.MAX_REQUEST_BYTES` bytes, nested at most
  :data:`~mbd.repair.launcher_protocol.MAX_DEPTH` deep.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import zenoh

from mbd.errors import MbdError
from mbd.repair.launcher_protocol import (
    MAX_DEPTH,
    MAX_REQUEST_BYTES,
    OPERATIONS,
    PREFIX,
    WORKER_OPERATIONS,
    check_timeout,
    status_to_json,
)
from mbd.repair.process_control import BatchStop, ProcessControl
from mbd.repair.stack import IDENTITY_OPERATION, StackIdentity
from mbd.rpc import RequestServer

__all__ = ["ProcessControlServer", "QUEUE_LIMIT"]

#: Requests waiting per lane; one more is answered "launcher is busy".
QUEUE_LIMIT = 64


class ProcessControlServer:
    """Answers ``<prefix>/<operation>`` queries with ``control``; :meth:`close` to stop."""

    def __init__(
        self,
        session: zenoh.Session,
        control: ProcessControl,
        prefix: str = PREFIX,
        identity: StackIdentity | None = None,
    ) -> None:
        self.control = control
        self.prefix = prefix
        self.identity = identity
        self._worker, self._reader, self._names = (
            RequestServer(session, name, capacity=QUEUE_LIMIT, max_bytes=MAX_REQUEST_BYTES, max_depth=MAX_DEPTH)
            for name in ("launcher", "launcher-reader", "launcher-components")
        )
        for op in OPERATIONS:
            lane = self._worker if op in WORKER_OPERATIONS else self._names if op == "components" else self._reader
            lane.route(f"{prefix}/{op}", partial(self.handle, op))
        if identity is not None:
            answer = identity.to_json()
            self._reader.route(f"{prefix}/{IDENTITY_OPERATION}", lambda _request: dict(answer))

    def __enter__(self) -> ProcessControlServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop answering; what waits is refused, each lane ends after the request it carries out."""
        self._names.close()
        self._reader.close()
        self._worker.close()

    def _component(self, request: dict[str, Any]) -> str:
        name = request.get("component")
        if not isinstance(name, str) or name not in self.control.components():
            raise MbdError(f"unknown component {str(name)[:80]!r}")
        return name

    def _stop_many(self, request: dict[str, Any]) -> Any:
        """``{"components": [X, ...], "timeouts": [S | null, ...]}``: stopped together when the
        control can (``stop_many``), else one after the other."""
        names, timeouts = request.get("components"), request.get("timeouts")
        known = self.control.components()
        if (
            not isinstance(names, list)
            or not names
            or len(names) > len(known)
            or not all(isinstance(n, str) and n in known for n in names)
        ):
            raise MbdError(f"unknown component in {str(names)[:80]!r}")
        if timeouts is None:
            timeouts = [None] * len(names)
        if not isinstance(timeouts, list) or len(timeouts) != len(names):
            raise MbdError("timeouts: one number (or null) per component")
        limits = [None if t is None else check_timeout(t) for t in timeouts]
        if isinstance(self.control, BatchStop):
            return self.control.stop_many(names, limits)
        return [self.control.stop(name, limit) for name, limit in zip(names, limits)]

    def handle(self, op: str, request: dict[str, Any]) -> dict[str, Any]:
        """The answer to one request (raises :class:`MbdError` for a bad one)."""
        control = self.control
        if op == "components":
            return {"components": list(control.components())}
        if op == "status":
            if "component" not in request:
                return {"statuses": [status_to_json(s) for s in control.statuses()]}
            return status_to_json(control.status(self._component(request)))
        if op == "stop" and "components" in request:
            return {"statuses": [status_to_json(s) for s in self._stop_many(request)]}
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
