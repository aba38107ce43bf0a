"""The conditional event observer: e1 is produced within n ms after each e2.

Seed Section 6.3, rule "produces e1 every n ms after e2" (the *Conditional event
production* observer of Section 6.5).  Yields ``correct(e1)``.

Each trigger e2 waits for the next e1.  The reading is false while a trigger has
waited more than n ms, and after an e1 that answered a trigger too late; it is
true after a trigger was answered in time; unknown before any trigger was
decided.  Several triggers before one e1 are all answered by it (the oldest
decides whether it was in time).
"""

from __future__ import annotations

from collections import deque
from typing import Any, ClassVar, Mapping

from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer, after, unreadable_reason
from mbd.observers.periodic import sample_bytes

__all__ = ["ConditionalObserver"]


class ConditionalObserver(Observer):
    """``<observer kind="conditional" connection="e1" after="e2" within-ms="n"/>``."""

    kind: ClassVar[str] = "conditional"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {"connection", "after", "key", "after-key", "within-ms", "payload"}
    )

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.connection = self.connection_name()
        self.trigger = self.connection_name("after")
        self.key = self.connection_key(self.connection)
        self.trigger_key = self.connection_key(self.trigger, "after-key")
        self.within = self.number("within-ms", positive=True) / 1000.0
        self.atoms = self.single_atom(f"correct({self.connection})")
        self.pending: deque[float] = deque()
        self.verdict: bool | None = None
        #: ``payload="json"``: a sample that is not one JSON object makes ``correct(e1)`` unknown for a while.
        self.json_payload = self.choice("payload", ("any", "json")) == "json"

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:
            read = (lambda sample: sample_bytes(sample.payload)) if self.json_payload else None
            self.subscribe(session, self.trigger_key, "trigger", read)
            self.subscribe(session, self.key, "response", read)

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        reason = unreadable_reason(payload) if self.json_payload else None
        if reason is not None:
            self.unreadable(at, self.trigger_key if kind == "trigger" else self.key, reason)
            return
        if kind == "trigger":
            if not self.pending:  # only the oldest unanswered trigger counts: one is kept
                self.pending.append(at)
        elif kind == "response" and self.pending:
            oldest = self.pending[0]
            self.verdict = at <= oldest + self.within
            self.pending.clear()

    def read(self, now: float) -> Mapping[str, bool | None]:
        verdict = self.verdict
        if self.pending and now > self.pending[0] + self.within:
            verdict = False
        return {atom: verdict for atom in self.atoms}

    def next_change(self, now: float) -> float:
        if not self.pending:
            return float("inf")
        deadline = self.pending[0] + self.within
        return after(deadline) if now <= deadline else float("inf")
