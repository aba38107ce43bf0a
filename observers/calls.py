"""The periodic method call observer: method m is called at least every n ms.

Seed Section 6.3, rule "calls m every n ms".  The seed intercepted CORBA calls;
a Zenoh query is seen only by its queryable, so a service announces each call it
handles with a ``put`` on the trace key ``<key>/@trace``
(:func:`mbd.observers.session.trace_key`), and this observer subscribes to it.  Yields ``correct(m)``.
"""

from __future__ import annotations

from typing import ClassVar

from mbd.observers.periodic import PeriodicObserver
from mbd.observers.session import trace_key

__all__ = ["CallsObserver"]


class CallsObserver(PeriodicObserver):
    """``<observer kind="calls" connection="m" period-ms="n" [key=".."]/>``.

    The periodic rule over the call trace key instead of the connection's own key.
    """

    kind: ClassVar[str] = "calls"

    def watched_key(self) -> str:
        return trace_key(self.key)

    @property
    def trace(self) -> str:
        return trace_key(self.key)
