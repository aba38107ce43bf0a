"""A :class:`~mbd.repair.process_control.ProcessControl` that drives a launcher over Zenoh.

A supervisor on another host (or process) restarts the robot's components with
it exactly as with a local controller.  A launcher that does not answer within
the call's time raises :class:`mbd.errors.RepairError`.
"""

from __future__ import annotations

from typing import Any, Sequence

import zenoh

from mbd.errors import RepairError
from mbd.repair.process_control import ComponentStatus
from robot.launcher.protocol import PREFIX, status_from_json
from robot.rpc import BadRequest, RequestError, call, check_timeout

__all__ = ["RemoteProcessControl"]


class RemoteProcessControl:
    """Process control over the launcher's queryables (``robot/launcher/*``)."""

    def __init__(self, session: zenoh.Session, prefix: str = PREFIX, timeout: float = 15.0) -> None:
        self.session = session
        self.prefix = prefix
        try:
            self.timeout = check_timeout(timeout)
        except BadRequest as error:
            raise RepairError(str(error)) from None

    def _ask(self, op: str, request: dict[str, Any], timeout: float | None = None) -> dict[str, Any]:
        wait = self.timeout if timeout is None else timeout
        try:
            return call(self.session, f"{self.prefix}/{op}", request, wait)
        except RequestError as error:
            if not error.answered:
                raise RepairError(f"the launcher at {self.prefix} did not answer {op} within {wait:g} s") from None
            raise RepairError(f"launcher: {error.message}") from None
        except BadRequest as error:
            raise RepairError(f"launcher {op}: {error}") from None

    def components(self) -> Sequence[str]:
        return tuple(self._ask("components", {})["components"])

    def status(self, component: str) -> ComponentStatus:
        return status_from_json(self._ask("status", {"component": component}))

    def statuses(self) -> list[ComponentStatus]:
        return [status_from_json(s) for s in self._ask("status", {})["statuses"]]

    def start(self, component: str) -> ComponentStatus:
        return status_from_json(self._ask("start", {"component": component}))

    def wait_ready(self, component: str, timeout: float) -> bool:
        return bool(self._ask("wait_ready", {"component": component, "timeout": timeout}, timeout + 5.0)["ready"])

    def stop(self, component: str, timeout: float | None = None) -> ComponentStatus:
        request: dict[str, Any] = {"component": component}
        if timeout is not None:
            request["timeout"] = timeout
        return status_from_json(self._ask("stop", request, (timeout or 10.0) + 10.0))

    def restart(self, stop: Sequence[str], start: Sequence[str], timeout: float = 10.0) -> list[ComponentStatus]:
        """Stop ``stop`` in that order, then start ``start`` in that order, each waited for."""
        answer = self._ask(
            "restart", {"stop": list(stop), "start": list(start), "timeout": timeout}, timeout * (len(start) + 1) + 20
        )
        return [status_from_json(s) for s in answer["statuses"]]
