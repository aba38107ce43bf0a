"""The periodic event observer: connection e is produced at least every n ms.

Seed Section 6.3, rule "produces e every n ms" (the *Periodic event production*
observer of Section 6.5, which watched the CORBA event channel; here the Zenoh
key of the connection).  Yields ``correct(e)``.
"""

from __future__ import annotations

from typing import Any, ClassVar, Mapping

from mbd.models.model import Declaration, Model
from mbd.observers.observer import MAX_READ_BYTES, Clock, Observer, after, unreadable_reason

__all__ = ["PeriodicObserver", "EveryPeriod"]


class EveryPeriod(Observer):
    """Something happens at least every ``period-ms``: the timing rule shared by
    the ``periodic``, ``calls`` and ``can`` kinds.

    Unknown until the first event or until a period passed without one; true while
    the last event is at most one period old; false as soon as it is older.
    """

    attributes: ClassVar[frozenset[str]] = frozenset({"period-ms"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.period = self.number("period-ms", positive=True) / 1000.0
        self.last_at: float | None = None
        self.count = 0

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        self.count += 1
        if self.last_at is None or at > self.last_at:
            self.last_at = at

    def read(self, now: float) -> Mapping[str, bool | None]:
        last = self.last_at
        if last is None:
            start = self.started_at
            if start is None:
                self.started_at = start = now
            verdict: bool | None = False if now > start + self.period else None
        else:
            verdict = now <= last + self.period
        return {atom: verdict for atom in self.atoms}

    def events_matter(self) -> bool:
        """While every atom is true, another event keeps it true: it can wait until the
        period's deadline (``wake_at``), when the queue is drained with its timestamps."""
        values = self.values
        for value in values.values():
            if value is not True:
                return True
        return not values

    def latency(self) -> float:
        """A stop shows once a whole period passed without an event."""
        return self.period

    def next_change(self, now: float) -> float:
        base = self.last_at if self.last_at is not None else self.started_at
        if base is None:
            return float("-inf")
        deadline = base + self.period
        return after(deadline) if now <= deadline else float("inf")


def sample_bytes(payload: Any) -> bytes:
    """A sample's bytes, or a marker that cannot be read when it is over :data:`MAX_READ_BYTES`."""
    if len(payload) > MAX_READ_BYTES:
        return b"<over the sample limit>"
    return bytes(payload.to_bytes())


class PeriodicObserver(EveryPeriod):
    """``<observer kind="periodic" connection="e" period-ms="n" [key=".."] [payload="json"]/>``.

    With ``payload="json"`` (every event of a JSON stack: :func:`mbd.robot.predictions.observers_for_stack`
    sets it) a sample that is not one JSON object is no production: ``correct(e)`` is unknown for
    a while (:meth:`~mbd.observers.observer.Observer.unreadable`), neither kept true by garbage nor
    turned false by it.
    """

    kind: ClassVar[str] = "periodic"
    attributes: ClassVar[frozenset[str]] = frozenset({"period-ms", "connection", "key", "payload"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.json_payload = self.choice("payload", ("any", "json")) == "json"
        self.connection = self.connection_name()
        self.key = self.connection_key(self.connection)
        self.atoms = self.single_atom(f"correct({self.connection})")

    def watched_key(self) -> str:
        """The Zenoh key whose samples count as the connection being produced."""
        return self.key

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:
            read = (lambda sample: sample_bytes(sample.payload)) if self.json_payload else None
            self.subscribe(session, self.watched_key(), "sample", read)

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        if self.json_payload and payload is not None:
            reason = unreadable_reason(payload)
            if reason is not None:
                self.unreadable(at, self.watched_key(), reason)
                return
        super().on_event(at, kind, payload)

    def take_events(self) -> None:
        """:meth:`on_event` for each queued sample, in one loop: the samples of a periodic key
        are most of what the observers receive (about 110 of the idle stack's 130 a second)."""
        if type(self).on_event is not PeriodicObserver.on_event:  # a kind that reads its events itself
            super().take_events()
            return
        inbox = self.inbox
        check = self.json_payload
        last, count = self.last_at, 0
        while inbox:
            at, _, payload = inbox.popleft()
            if check and payload is not None:
                reason = unreadable_reason(payload)  # orjson alone for a readable sample (is_json_object)
                if reason is not None:
                    self.unreadable(at, self.watched_key(), reason)
                    continue
            count += 1
            if last is None or at > last:
                last = at
        self.last_at, self.count = last, self.count + count
