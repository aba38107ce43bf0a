"""Samples fetched by the owner's loop instead of pushed into Python: the agent's session.

A Zenoh subscriber with a Python callback costs a hand-over to Python per sample (the
interpreter lock taken from Zenoh's thread, a sample object, the call).  In the hub
(:mod:`mbd.observers.agent`) the observers' subscribers are instead declared with a bounded
ring channel (:class:`zenoh.handlers.RingChannel`: Zenoh's thread never waits, the
oldest sample is dropped when the loop falls that far behind, as an observer's inbox
does) and :meth:`PumpedSession.pump` hands what arrived to the observers' callbacks, in
arrival order, from the owner's thread, just before its monitor evaluates.

The arrival time an observer takes in its callback stays the arrival time: while a
sample is handed over, the monitor's :class:`PumpClock` answers the time the hub's
router stamped on it (its timestamp, from the same machine's clock), not the time of the
pump; a sample without a timestamp counts as arriving at the pump (at most one tick
late).  Anything but ``declare_subscriber`` (liveliness, queries) is the wrapped session's.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    import zenoh

__all__ = ["PumpClock", "PumpedSession", "RING_SIZE"]

#: Samples a key's ring holds between two pumps (10 Hz keys and a 20 Hz pump need 1).
RING_SIZE = 256


class PumpClock:
    """A monotonic clock that answers a sample's arrival time while it is being handed over."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self._local = threading.local()

    def __call__(self) -> float:
        at = getattr(self._local, "at", None)
        return self.clock() if at is None else float(at)

    def handing(self, at: float | None) -> None:
        """Answer ``at`` in this thread until called with None."""
        self._local.at = at


class _Pumped:
    def __init__(self, subscriber: Any, callback: Callable[[zenoh.Sample], None]) -> None:
        self.subscriber, self.callback = subscriber, callback


class _Handle:
    def __init__(self, owner: PumpedSession, pumped: _Pumped) -> None:
        self._owner, self._pumped = owner, pumped

    def undeclare(self) -> None:
        self._owner._leave(self._pumped)


def _ring(size: int) -> Any:
    import zenoh

    return zenoh.handlers.RingChannel(size)


class PumpedSession:
    """A session whose subscribers are drained by :meth:`pump` (see the module's text).

    ``ring`` builds a subscriber's channel (Zenoh's ring channel of :data:`RING_SIZE`;
    tests pass their own session and channels).
    """

    def __init__(self, session: Any, clock: PumpClock, ring: Callable[[int], Any] = _ring) -> None:
        self._session = session
        self.clock = clock
        self._ring = ring
        self._pumped: list[_Pumped] = []
        self._lock = threading.Lock()
        self.dropped_timestamps = 0

    def declare_subscriber(self, key: str, callback: Callable[[zenoh.Sample], None]) -> _Handle:
        subscriber = self._session.declare_subscriber(key, self._ring(RING_SIZE))
        pumped = _Pumped(subscriber, callback)
        with self._lock:
            self._pumped = [*self._pumped, pumped]
        return _Handle(self, pumped)

    def _leave(self, pumped: _Pumped) -> None:
        with self._lock:
            if pumped not in self._pumped:
                return
            self._pumped = [p for p in self._pumped if p is not pumped]
        try:
            pumped.subscriber.undeclare()
        except Exception:  # the session may be closed already
            pass

    def _arrival(self, sample: zenoh.Sample, now: float, offset: float) -> float:
        stamp = getattr(sample, "timestamp", None)
        if stamp is None:
            return now
        try:
            at = stamp.get_time_as_ntp64().as_secs_f64() - offset  # Unix seconds, without a datetime
        except Exception:
            self.dropped_timestamps += 1
            return now
        return now if at > now else at

    def pump(self) -> int:
        """Hand every sample that arrived to its callback, in arrival order; how many were handed over."""
        clock = self.clock
        now = clock.clock()
        offset = time.time() - now  # wall clock minus monotonic, for the router's stamps
        arrived: list[tuple[float, int, Callable[[zenoh.Sample], None], zenoh.Sample]] = []
        for pumped in self._pumped:
            receive = pumped.subscriber.try_recv
            while True:
                sample = receive()
                if sample is None:
                    break
                arrived.append((self._arrival(sample, now, offset), len(arrived), pumped.callback, sample))
        if len(self._pumped) > 1:
            arrived.sort(key=lambda item: (item[0], item[1]))  # one order across keys (conditional observers)
        try:
            for at, _, callback, sample in arrived:
                clock.handing(at)
                callback(sample)
        finally:
            clock.handing(None)
        return len(arrived)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._session, name)
