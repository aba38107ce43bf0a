"""Truth-value changes of inReach over a static series in the manner of the seed's Table 5.1."""

from __future__ import annotations

import statistics

import pytest

from mbd.robot.planning.grounding import GroundedPredicate
from mbd.robot.planning.series import SEED_TABLE_5_1, static_series, table_row


def _changes_by_definition(series: list[float], th: float, h: float) -> int:
    """Section 5.2's COND_distance_pred written out, from l = false, counting flips."""
    value, changes = False, 0
    for x in series:
        new = (x < th + h) if value else (x < th - h)
        changes += new != value
        value = new
    return changes


@pytest.mark.parametrize("seed", range(5))
def test_the_series_has_the_statistics_of_table_5_1(seed: int) -> None:
    series = static_series(seed=seed)
    assert len(series) == SEED_TABLE_5_1["count"]
    assert statistics.fmean(series) == pytest.approx(5202.0, abs=1e-6)
    assert statistics.pstdev(series) == pytest.approx(385.0, abs=1e-6)
    assert max(series) - min(series) == pytest.approx(1403.0, abs=1e-3)


@pytest.mark.parametrize("seed", range(5))
def test_hysteresis_sizes_of_the_table_reduce_the_changes_as_in_the_seed(seed: int) -> None:
    series = static_series(seed=seed)
    row = table_row(series)
    n0, n_sigma, n_third, n_half = row.changes
    assert n0 > n_sigma >= n_third >= n_half
    assert n_half <= 1  # at most the one change from the initial false (Table 5.2's note)
    for h, n in zip((0.0, row.sigma, row.delta / 3, row.delta / 2), row.changes):
        assert n == _changes_by_definition(series, row.mean, h)


def test_the_planners_grounded_predicate_counts_the_same_changes() -> None:
    series = static_series(seed=3)
    row = table_row(series)
    predicate = GroundedPredicate("in_reach(goal)", row.mean, row.sigma)
    flips, last = 0, False
    for x in series:
        now = predicate.update(x)
        flips += now != last
        last = now
    assert flips == row.changes[1]


def test_independent_noise_flips_far_more_than_the_slow_swings_of_the_seeds_series() -> None:
    slow = table_row(static_series(phi=0.95, seed=1)).changes[0]
    white = table_row(static_series(phi=0.0, seed=1)).changes[0]
    assert white > 2 * slow
