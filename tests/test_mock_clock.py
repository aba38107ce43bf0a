"""The mock clock the tests pass to code that takes a clock."""

from __future__ import annotations

import pytest

from mbd.testing import MockClock


def test_the_mock_clock_moves_only_forward_and_only_when_told() -> None:
    clock = MockClock(10.0)
    assert clock() == clock() == 10.0
    assert clock.advance(0.5) == 10.5 == clock()
    with pytest.raises(ValueError):
        clock.advance(-1.0)


def test_a_stepping_mock_clock_moves_at_every_reading() -> None:
    ticking = MockClock(step=1.0)
    assert (ticking(), ticking(), ticking.now) == (1.0, 2.0, 2.0)
