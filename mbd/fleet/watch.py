"""The fleet view's Zenoh side: one session to a router, every robot's supervisor keys.

:class:`FleetWatch` subscribes, across every namespace, to the supervisors' status
samples and events (``*/robot/supervisor/status``, ``*/robot/supervisor/events``)
and watches their liveliness tokens (``*/robot/supervisor/alive``, history
included, so robots already up are seen at once).  Zenoh's callbacks only enqueue;
one thread of the watch applies the samples to a :class:`~mbd.fleet.state.FleetState`
in order, checks for silence every :data:`EXPIRY_TICK` seconds, and hands each
changed robot to the listeners.  The session is fleet-wide: it has no namespace,
presents the ``observer`` identity (reading is all it needs) and follows the
security in force (:mod:`mbd.security`).
"""

from __future__ import annotations

import json
import queue
import threading
import time
from typing import TYPE_CHECKING, Any, Callable

from mbd.errors import StackUnavailableError, UsageError
from mbd.fleet.state import DEFAULT_STALE, FleetState, RobotView, robot_of
from mbd.security import apply_session_security, resolve_security
from mbd.security.settings import OBSERVER

if TYPE_CHECKING:
    import zenoh

__all__ = ["FleetWatch", "open_fleet_session", "EXPIRY_TICK", "SUPERVISOR_PREFIX"]

#: Seconds between two checks for silent supervisors.
EXPIRY_TICK = 0.2
#: Where each robot's supervisor publishes, under the robot's namespace.
SUPERVISOR_PREFIX = "robot/supervisor"

Listener = Callable[[RobotView, float], None]


def open_fleet_session(endpoint: str) -> Any:
    """A client session to the router on ``endpoint``, in no namespace, as ``observer``."""
    import zenoh

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    try:
        apply_session_security(config, resolve_security(), OBSERVER, connect=[endpoint])
    except UsageError as refused:
        raise UsageError(f"--connect: {refused}") from None
    try:
        return zenoh.open(config)
    except zenoh.ZError:
        raise StackUnavailableError(
            f"no router answers on {endpoint}: nothing listens there, or it refused our credentials"
        ) from None


class FleetWatch:
    """Every robot's supervisor, watched on ``session``; :meth:`start`, :meth:`close`, listeners."""

    def __init__(
        self,
        session: Any,
        *,
        prefix: str = SUPERVISOR_PREFIX,
        stale: float = DEFAULT_STALE,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.session = session
        self.prefix = prefix.strip("/")
        self.state = FleetState(stale)
        self.clock = clock
        self._inbox: queue.SimpleQueue[tuple[str, str, Any] | None] = queue.SimpleQueue()
        self._listeners: list[Listener] = []
        self._lock = threading.Lock()
        self._declared: list[Any] = []
        self._thread: threading.Thread | None = None
        self._samples = 0

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(view, unix_seconds)`` for every change (on the watch's thread)."""
        with self._lock:
            self._listeners.append(listener)

    def robots(self) -> list[RobotView]:
        with self._lock:
            return self.state.robots()

    @property
    def samples(self) -> int:
        """How many samples the watch has applied (for the benchmark)."""
        return self._samples

    def start(self) -> None:
        import zenoh

        def status(sample: zenoh.Sample) -> None:
            self._inbox.put(("status", str(sample.key_expr), sample.payload.to_bytes()))

        def event(sample: zenoh.Sample) -> None:
            self._inbox.put(("event", str(sample.key_expr), sample.payload.to_bytes()))

        def alive(sample: zenoh.Sample) -> None:
            self._inbox.put(("alive", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

        self._thread = threading.Thread(target=self._run, name="mbd-fleet", daemon=True)
        self._thread.start()
        self._declared = [
            self.session.declare_subscriber(f"*/{self.prefix}/status", status),
            self.session.declare_subscriber(f"*/{self.prefix}/events", event),
            self.session.liveliness().declare_subscriber(f"*/{self.prefix}/alive", alive, history=True),
        ]

    def close(self) -> None:
        for declared in self._declared:
            try:
                declared.undeclare()
            except Exception:  # a closed session
                pass
        self._declared = []
        self._inbox.put(None)
        if self._thread is not None:
            self._thread.join(5)
            self._thread = None

    def _run(self) -> None:
        suffixes = {
            "status": f"{self.prefix}/status",
            "event": f"{self.prefix}/events",
            "alive": f"{self.prefix}/alive",
        }
        next_expiry = self.clock() + EXPIRY_TICK
        while True:
            try:
                item = self._inbox.get(timeout=max(0.0, next_expiry - self.clock()))
            except queue.Empty:
                item = ("expire", "", None)
            if item is None:
                return
            what, key, value = item
            now = self.clock()
            with self._lock:
                if what == "expire":
                    changed = self.state.expire(now)
                    next_expiry = now + EXPIRY_TICK
                else:
                    robot = robot_of(key, suffixes[what])
                    if robot is None:
                        continue
                    self._samples += 1
                    if what == "status":
                        changed = self.state.status(robot, value, now)
                    elif what == "event":
                        changed = self.state.event(robot, value, now)
                    else:
                        changed = self.state.alive(robot, bool(value), now)
                listeners = list(self._listeners)
            stamp = time.time()
            for view in changed:
                for listener in listeners:
                    try:
                        listener(view, stamp)
                    except Exception:  # a listener never stops the watch
                        pass
