"""The fixed-rate pacing of the services' and the simulator's loops, on a mock clock."""

from __future__ import annotations

import threading

import pytest

from mbd.robot.pacing import Pacer
from mbd.testing import MockClock


class SleepingEvent(threading.Event):
    """A stop event whose waits move the mock clock and are recorded."""

    def __init__(self, clock: MockClock) -> None:
        super().__init__()
        self.clock = clock
        self.waits: list[float] = []

    def wait(self, timeout: float | None = None) -> bool:
        assert timeout is not None
        self.waits.append(round(timeout, 9))
        self.clock.advance(timeout)
        return self.is_set()


def test_cycles_shorter_than_the_period_keep_the_rate() -> None:
    clock = MockClock(100.0)
    stopping = SleepingEvent(clock)
    pacer = Pacer(10.0, stopping, clock)
    for _ in range(5):
        clock.advance(0.03)  # the cycle's work
        pacer.wait()
    assert stopping.waits == [0.07] * 5
    assert clock.now == pytest.approx(100.5)


def test_a_late_cycle_is_followed_at_once_and_the_schedule_counts_on_from_then() -> None:
    clock = MockClock(0.0)
    stopping = SleepingEvent(clock)
    pacer = Pacer(10.0, stopping, clock)
    clock.advance(0.35)  # overran three periods and a half
    pacer.wait()
    assert stopping.waits == []  # no wait, and no burst of catch-up cycles after it
    clock.advance(0.02)
    pacer.wait()
    assert stopping.waits == [0.08]
    assert clock.now == pytest.approx(0.45)


def test_a_rate_that_is_not_positive_is_refused() -> None:
    with pytest.raises(ValueError, match="positive"):
        Pacer(0.0, threading.Event())
