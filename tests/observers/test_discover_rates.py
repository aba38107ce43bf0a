"""The period rule of ``mbd discover``: percentiles against a brute force, and the
period and grace it derives from a series of arrivals."""

from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.observers.discover.rates import (
    DEFAULT_GRACE_MS,
    MARGIN,
    MIN_PERIOD_MS,
    MIN_SAMPLES,
    gaps,
    measure_rate,
    percentile,
    round_up_ms,
)
from tests.budget import examples

values = st.lists(st.floats(min_value=0, max_value=1e4, allow_nan=False), min_size=1, max_size=60)


@given(values, st.floats(min_value=0.5, max_value=100))
def test_percentile_is_the_smallest_value_with_q_percent_at_or_below_it(xs: list[float], q: float) -> None:
    p = percentile(xs, q)
    assert p in xs
    assert sum(1 for x in xs if x <= p) >= q / 100 * len(xs) - 1e-9
    smaller = [x for x in xs if x < p]
    if smaller:
        below = max(smaller)
        assert sum(1 for x in xs if x <= below) < q / 100 * len(xs)


@given(st.floats(min_value=0.001, max_value=1e6, allow_nan=False))
def test_round_up_gives_a_round_number_not_below_the_value(ms: float) -> None:
    rounded = round_up_ms(ms)
    step = 10 if ms <= 1000 else 100 if ms <= 10_000 else 1000
    assert rounded % step == 0
    assert ms - 1e-6 <= rounded < ms + step


@settings(max_examples=examples(200))
@given(st.lists(st.floats(min_value=0.0, max_value=5.0, allow_nan=False), min_size=0, max_size=80))
def test_period_covers_three_times_the_p99_gap_and_grace_two_periods(steps: list[float]) -> None:
    arrivals = [sum(steps[:i]) for i in range(len(steps) + 1)]
    rate = measure_rate(arrivals)
    if len(arrivals) < MIN_SAMPLES:
        assert rate is None
        return
    assert rate is not None
    between = sorted(gaps(arrivals))
    p99 = between[math.ceil(0.99 * len(between)) - 1] * 1000
    assert math.isclose(rate.p99_gap_ms, p99, rel_tol=1e-9, abs_tol=1e-9)
    assert rate.period_ms >= MARGIN * p99 - 1e-6 and rate.period_ms >= MIN_PERIOD_MS
    assert rate.period_ms == max(MIN_PERIOD_MS, round_up_ms(MARGIN * p99))
    assert rate.grace_ms >= max(DEFAULT_GRACE_MS, 2 * rate.period_ms)
    assert rate.samples == len(arrivals)


def test_a_jittered_20_hz_series_gets_a_period_near_three_gaps() -> None:
    rng = random.Random(7)
    at, arrivals = 0.0, []
    for _ in range(200):
        arrivals.append(at)
        at += 0.05 + rng.uniform(-0.005, 0.005)
    rate = measure_rate(arrivals)
    assert rate is not None
    assert 19 < rate.hz < 21
    assert 150 <= rate.period_ms <= 170
    assert rate.grace_ms == 1000


def test_four_samples_are_too_few_for_a_rate() -> None:
    assert measure_rate([0.0, 0.1, 0.2, 0.3]) is None
    assert measure_rate([0.0, 0.1, 0.2, 0.3, 0.4]) is not None
