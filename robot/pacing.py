"""The pacing of a fixed-rate loop: the services' cycles and the simulator's steps.

Each cycle is due one period after the previous one was due, so the rate holds
however long the cycles take within their period.  A cycle that overruns does
not make the next ones run back to back to catch up: the late cycle starts at
once and the schedule counts on from then (tokio's ``MissedTickBehavior::Delay``),
as a real controller drops the ticks it missed.  Waits end early when the loop's
``stopping`` event is set, so SIGTERM ends a loop within one cycle.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

__all__ = ["Pacer"]


class Pacer:
    """Waits, between two cycles of a loop at ``rate_hz``, until the next cycle is due."""

    def __init__(self, rate_hz: float, stopping: threading.Event, clock: Callable[[], float] = time.monotonic) -> None:
        if not rate_hz > 0:
            raise ValueError(f"a loop's rate must be positive, not {rate_hz!r}")
        self.period = 1.0 / rate_hz
        self.stopping = stopping
        self.clock = clock
        self._due = clock()

    def wait(self) -> None:
        """Wait for the next cycle (or until ``stopping`` is set); at once when it is already late."""
        self._due += self.period
        delay = self._due - self.clock()
        if delay > 0:
            self.stopping.wait(delay)
        else:
            self._due = self.clock()
