"""Helpers for testing code that takes a clock (the habit of ``trio.testing.MockClock``).

Every part of mbd that waits or measures time takes a ``clock`` argument (a
callable returning monotonic seconds); tests pass a :class:`MockClock` and move
it themselves, so that timing logic is tested without sleeping.
"""

from __future__ import annotations

__all__ = ["MockClock"]


class MockClock:
    """A monotonic clock that moves only when told to.

    ``clock()`` is the current time, ``clock.advance(s)`` moves it forward and
    returns the new time; ``clock.now`` may also be set directly.  With ``step``,
    every reading first moves the clock ``step`` seconds forward (time passes
    whenever the code under test looks at it).
    """

    def __init__(self, start: float = 0.0, step: float = 0.0) -> None:
        if step < 0:
            raise ValueError("a monotonic clock does not go back")
        self.now = start
        self.step = step

    def __call__(self) -> float:
        self.now += self.step
        return self.now

    def advance(self, seconds: float) -> float:
        """Move the clock ``seconds`` forward (never back); the new time."""
        if seconds < 0:
            raise ValueError("a monotonic clock does not go back")
        self.now += seconds
        return self.now

    def __repr__(self) -> str:
        return f"MockClock(now={self.now!r})"
