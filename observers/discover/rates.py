"""The period rule: from the arrival times seen on a key to an observer's period and grace.

A ``periodic`` observer (seed Section 6.3, "produces e every n ms") reports false once
no sample came for n ms, so n must cover the longest gap a healthy publisher leaves,
with margin for the load of the machine.  The rule: n is three times the 99th
percentile of the inter-arrival gaps (nearest rank), rounded up to a round number of
milliseconds (a multiple of 10 below 1 s, of 100 below 10 s, of 1000 above), and never
below :data:`MIN_PERIOD_MS`, the supervisor's default tick.  The start-up grace is twice
that period, and never below the observers' default of 1 s.  A key needs at least
:data:`MIN_SAMPLES` samples before it has a rate: fewer say nothing about regularity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ["MIN_SAMPLES", "MIN_PERIOD_MS", "MARGIN", "Rate", "gaps", "percentile", "round_up_ms", "measure_rate"]

#: Samples a key needs before a rate (and an observer) is derived from it.
MIN_SAMPLES = 5
#: The smallest period written (ms): the supervisor's default tick.
MIN_PERIOD_MS = 50
#: The period is this many times the 99th-percentile gap.
MARGIN = 3.0
#: The start-up grace is this many periods, at least the observers' default grace.
GRACE_PERIODS = 2.0
DEFAULT_GRACE_MS = 1000


@dataclass(frozen=True)
class Rate:
    """What the arrivals on one key measured: samples, rate, gaps, and the observer timing."""

    samples: int
    hz: float
    median_gap_ms: float
    p99_gap_ms: float
    period_ms: int
    grace_ms: int


def gaps(arrivals: Sequence[float]) -> list[float]:
    """The gaps between consecutive arrival times (seconds), in arrival order."""
    ordered = sorted(arrivals)
    return [b - a for a, b in zip(ordered, ordered[1:])]


def percentile(values: Sequence[float], q: float) -> float:
    """The ``q`` percentile (0 < q <= 100) by nearest rank: the smallest value with at
    least q % of the values at or below it."""
    if not values:
        raise ValueError("percentile of no values")
    if not 0 < q <= 100:
        raise ValueError(f"percentile {q} outside (0, 100]")
    ordered = sorted(values)
    rank = max(1, math.ceil(q / 100.0 * len(ordered)))
    return ordered[rank - 1]


def round_up_ms(ms: float) -> int:
    """``ms`` rounded up to a round number: a multiple of 10 below 1 s, of 100 below 10 s,
    of 1000 from there."""
    step = 10 if ms <= 1000 else 100 if ms <= 10_000 else 1000
    return int(math.ceil(ms / step - 1e-9) * step)


def measure_rate(arrivals: Sequence[float]) -> Rate | None:
    """The rate and observer timing of a key from its arrival times (seconds, any epoch);
    None with fewer than :data:`MIN_SAMPLES` samples."""
    if len(arrivals) < MIN_SAMPLES:
        return None
    between = gaps(arrivals)
    span = sum(between)
    median = percentile(between, 50) * 1000.0
    p99 = percentile(between, 99) * 1000.0
    period = max(MIN_PERIOD_MS, round_up_ms(MARGIN * p99))
    grace = max(DEFAULT_GRACE_MS, round_up_ms(GRACE_PERIODS * period))
    hz = len(between) / span if span > 0 else math.inf
    return Rate(samples=len(arrivals), hz=hz, median_gap_ms=median, p99_gap_ms=p99, period_ms=period, grace_ms=grace)
