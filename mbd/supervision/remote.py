"""The supervisor's Zenoh side: its session to the stack and the launcher's process control.

The supervisor is a client of the stack's router (the launcher holds it), never
the router itself, so killing the supervisor leaves the stack running (seed
Chapter 6: a failure of the diagnosis system must not hurt the control system).
Sessions are loopback only, multicast scouting off.  :class:`LauncherControl`
implements :class:`~mbd.repair.process_control.ProcessControl` over the
launcher's queryables (docs/repair.md: ``<prefix>/components``, ``status``,
``start``, ``stop``, ``wait_ready``); a launcher that does not answer is a
:class:`~mbd.errors.StackUnavailableError` when first asked, a
:class:`~mbd.errors.RepairError` during a repair.
"""

from __future__ import annotations

import json
from typing import Any, Sequence

from mbd.errors import RepairError, StackUnavailableError, UsageError
from mbd.repair.process_control import ComponentStatus

__all__ = ["DEFAULT_ENDPOINT", "LAUNCHER_PREFIX", "open_stack_session", "LauncherControl", "status_from_json"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
LAUNCHER_PREFIX = "robot/launcher"


def _check_loopback(endpoint: str) -> None:
    if not endpoint.startswith("tcp/"):
        raise UsageError(f"--connect {endpoint!r} is not a tcp/HOST:PORT endpoint")
    host = endpoint[4:].rsplit(":", 1)[0].strip("[]")
    if not (host.startswith("127.") or host in ("localhost", "::1")):
        raise UsageError(f"--connect {endpoint!r} is not on loopback")


def open_stack_session(endpoint: str | None) -> Any:
    """A Zenoh client session to the stack's router on ``endpoint`` (None: an isolated peer)."""
    import zenoh

    config = zenoh.Config()
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    if endpoint is None:
        config.insert_json5("mode", '"peer"')
        config.insert_json5("listen/endpoints", "[]")
    else:
        _check_loopback(endpoint)
        config.insert_json5("mode", '"client"')
        config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    try:
        return zenoh.open(config)
    except zenoh.ZError:
        raise StackUnavailableError(f"no stack answers on {endpoint}: nothing listens there") from None


def status_from_json(data: dict[str, Any]) -> ComponentStatus:
    return ComponentStatus(
        component=str(data["component"]), state=str(data["state"]),
        pids=tuple(int(p) for p in data.get("pids", ())), expected=int(data.get("expected", 1)),
        exit_code=data.get("exit_code"), detail=str(data.get("detail", "")), started_at=data.get("started_at"),
    )


class LauncherControl:
    """Process control over a launcher's Zenoh queryables."""

    def __init__(self, session: Any, prefix: str = LAUNCHER_PREFIX, timeout: float = 15.0) -> None:
        self.session = session
        self.prefix = prefix
        self.timeout = timeout
        self._components: tuple[str, ...] | None = None

    def _ask(self, op: str, request: dict[str, Any], timeout: float | None = None) -> dict[str, Any]:
        wait = self.timeout if timeout is None else timeout
        for reply in self.session.get(f"{self.prefix}/{op}", payload=json.dumps(request), timeout=wait):
            if reply.ok is None:
                continue
            answer = json.loads(reply.ok.payload.to_bytes())
            if "error" in answer:
                raise RepairError(f"launcher: {answer['error']}")
            return dict(answer)
        raise RepairError(f"the launcher at {self.prefix} did not answer {op} within {wait:g} s")

    def check(self, timeout: float = 5.0) -> tuple[str, ...]:
        """The launcher's components; StackUnavailableError when it does not answer."""
        try:
            self._components = tuple(self._ask("components", {}, timeout)["components"])
        except RepairError as error:
            raise StackUnavailableError(f"the stack's launcher does not answer: {error.message}") from None
        return self._components

    def components(self) -> Sequence[str]:
        if self._components is None:
            self._components = tuple(self._ask("components", {})["components"])
        return self._components

    def managed(self) -> frozenset[str]:
        return frozenset(self.components())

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
