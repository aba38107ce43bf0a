"""The liveliness observer: a Zenoh liveliness token is present.

Beyond the seed: Zenoh's liveliness tokens vanish when the declaring session
undeclares them or dies, which tells process presence without the process
table (and across machines).  Yields ``correct_processes(x)`` for a component,
or ``correct(e)`` for a connection.
"""

from __future__ import annotations

from typing import Any, ClassVar, Mapping

import zenoh

from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer

__all__ = ["LivelinessObserver", "HISTORY_WAIT"]

#: Seconds to wait for the history of present tokens before "no token" is false.
HISTORY_WAIT = 0.5


class LivelinessObserver(Observer):
    """``<observer kind="liveliness" component="x" token="robot/alive/x"/>``."""

    kind: ClassVar[str] = "liveliness"
    attributes: ClassVar[frozenset[str]] = frozenset({"token", "component", "connection"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.token = self.text("token")
        has_component = self.optional("component") is not None
        has_connection = self.optional("connection") is not None
        if has_component == has_connection:
            raise self.error("<observer kind='liveliness'> needs exactly one of component or connection")
        if has_component:
            self.atoms = self.single_atom(f"correct_processes({self.component_name()})")
        else:
            self.atoms = self.single_atom(f"correct({self.connection_name()})")
        self.alive: set[str] = set()
        self.answered = False

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:
            put = zenoh.SampleKind.PUT
            self.subscribe(
                session,
                self.token,
                lambda sample: "alive" if sample.kind == put else "gone",
                lambda sample: str(sample.key_expr),
                liveliness=True,
                history=True,
            )

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        self.answered = True
        if kind == "alive":
            self.alive.add(str(payload))
        elif kind == "gone":
            self.alive.discard(str(payload))

    def read(self, now: float) -> Mapping[str, bool | None]:
        verdict: bool | None
        if self.alive:
            verdict = True
        elif self.answered:
            verdict = False
        else:
            # No token seen yet: unknown while the history query may still answer.
            start = self.started_at if self.started_at is not None else now
            verdict = False if now >= start + HISTORY_WAIT else None
        return {atom: verdict for atom in self.atoms}

    def next_change(self, now: float) -> float:
        if self.started_at is None:
            return float("-inf")
        if self.alive or self.answered:
            return float("inf")  # only an event changes it
        deadline = self.started_at + HISTORY_WAIT
        return deadline if now < deadline else float("inf")
