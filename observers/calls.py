"""The periodic method call observer: method m is called at least every n ms.

Seed Section 6.3, rule "calls m every n ms".  The seed intercepted CORBA calls;
a Zenoh query is seen only by its queryable, so a service announces each call it
handles with a ``put`` on the trace key ``<key>/@trace``
(:func:`observers.session.trace_key`, :func:`observers.session.announce_call`),
and this observer subscribes to it.  Yields ``correct(m)``.
"""

from __future__ import annotations

from typing import Any, ClassVar

from mbd.models.model import Declaration, Model

from observers.observer import Clock
from observers.periodic import EveryPeriod
from observers.session import trace_key

__all__ = ["CallsObserver"]


class CallsObserver(EveryPeriod):
    """``<observer kind="calls" connection="m" period-ms="n" [key=".."]/>``."""

    kind: ClassVar[str] = "calls"
    attributes: ClassVar[frozenset[str]] = frozenset({"period-ms", "connection", "key"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.connection = self.connection_name()
        self.key = self.connection_key(self.connection)
        self.trace = trace_key(self.key)
        self.atoms = self.single_atom(f"correct({self.connection})")

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:
            inbox = self.inbox
            self.own(session.declare_subscriber(
                self.trace, lambda sample: inbox.append((clock(), "call", None))
            ))
