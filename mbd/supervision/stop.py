"""Stop requests that a signal handler may make: ``mbd supervise``'s SIGTERM and SIGINT.

A Python signal handler runs in the main thread between two bytecodes, and the main
thread may then be inside :class:`threading.Event`'s own ``with self._cond`` (waiting,
setting or clearing it).  That condition's lock is not reentrant, so an Event set from the
handler can deadlock the process in that window.  :class:`SignalSafeEvent` is an Event over
a reentrant lock: a set made by a handler in that window either is seen by the interrupted
wait or, at worst, ends it at its timeout (the supervisor's loop waits at most a second).

:class:`StopRequest` tells its listeners at once when it is set, so the supervisor's loop
needs no thread that polls it (:meth:`mbd.supervision.loop.SupervisorLoop.watch`; a plain
Event is still polled ten times a second).
"""

from __future__ import annotations

import threading
from typing import Callable

__all__ = ["SignalSafeEvent", "StopRequest"]


class SignalSafeEvent(threading.Event):
    """A :class:`threading.Event` that a signal handler of the main thread may set."""

    def __init__(self) -> None:
        super().__init__()
        # Event's methods all go through this condition; over an RLock a handler's set()
        # re-enters what the interrupted main thread holds instead of waiting for it
        self._cond = threading.Condition(threading.RLock())


class StopRequest(SignalSafeEvent):
    """A stop request: an Event that also calls each listener when it is set."""

    def __init__(self) -> None:
        super().__init__()
        self._listeners: list[Callable[[], None]] = []

    def listen(self, listener: Callable[[], None]) -> Callable[[], None]:
        """Call ``listener`` when the request is made (at once if it was); returns what
        ends the listening."""
        self._listeners = [*self._listeners, listener]
        if self.is_set():
            listener()

        def unlisten() -> None:
            self._listeners = [other for other in self._listeners if other is not listener]

        return unlisten

    def set(self) -> None:
        super().set()
        for listener in self._listeners:
            listener()
