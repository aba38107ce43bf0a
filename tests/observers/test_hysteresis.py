"""Predicate hysteresis (seed Chapter 5): the shape of Table 5.1 on a noisy series."""

from __future__ import annotations

import random
import statistics

import pytest

from mbd.errors import ModelError
from mbd.observers.hysteresis import Hysteresis, count_changes
from mbd.observers.value import ValueObserver, extract_number
from mbd.testing import MockClock

from .observer_helpers import declaration, robot_model


def static_series() -> list[float]:
    """A static measurement like Table 5.1's: 735 readings around 5202 mm, sigma 385 mm."""
    rng = random.Random(5)
    return [rng.gauss(5202.0, 385.0) for _ in range(735)]


def test_hysteresis_reduces_flips_in_the_shape_of_table_5_1() -> None:
    series = static_series()
    sigma = statistics.pstdev(series)
    delta = max(series) - min(series)
    threshold = (max(series) + min(series)) / 2  # the predicate's boundary inside the noise
    flips = {
        label: count_changes(series, threshold, size)
        for label, size in [("0", 0.0), ("sigma", sigma), ("delta/3", delta / 3), ("delta/2", delta / 2)]
    }
    # Table 5.1: 61, 17, 11, 0.  No hysteresis flips most, half the range least.
    assert flips["0"] > flips["sigma"] >= flips["delta/3"] >= flips["delta/2"]
    assert flips["0"] > 100
    # At most the extreme readings touch a band of half the range (0 in the seed).
    assert flips["delta/2"] <= 2
    assert flips["delta/2"] == min(flips.values())


def test_distance_predicate_holds_until_value_exceeds_threshold_plus_size() -> None:
    in_reach = Hysteresis(1200.0, size=100.0, when="below")  # seed: inReach, th 1.20 m
    assert in_reach.state is False  # the seed initialises every predicate false
    assert in_reach.update(1150.0) is False  # below th but not below th - h
    assert in_reach.update(1099.0) is True
    assert in_reach.update(1299.0) is True  # kept while below th + h
    assert in_reach.update(1300.0) is False
    assert in_reach.update(1150.0) is False


def test_relative_hysteresis_is_a_fraction_of_the_threshold() -> None:
    moving = Hysteresis(2.0, relative=0.25, when="above")  # band 1.5 .. 2.5
    assert moving.update(2.4) is False
    assert moving.update(2.51) is True
    assert moving.update(1.51) is True
    assert moving.update(1.5) is False
    assert count_changes([2.6, 1.6, 2.4, 1.6, 1.4], 2.0, relative=0.25, when="above") == 2


def test_hysteresis_rejects_both_sizes_and_negative_sizes() -> None:
    with pytest.raises(ValueError):
        Hysteresis(1.0, size=0.1, relative=0.1)
    with pytest.raises(ValueError):
        Hysteresis(1.0, size=-0.1)


def value_observer(clock: MockClock, **attributes: str) -> ValueObserver:
    attributes.setdefault("grace_ms", "0")
    observer = ValueObserver(
        declaration("value", connection="Odometry", atom="obs_move(v)", **attributes), robot_model()
    )
    observer.setup(None, clock)
    return observer


def test_value_observer_grounds_obs_move_with_absolute_hysteresis() -> None:
    clock = MockClock(100.0)
    observer = value_observer(clock, field="speed", threshold="0.05", hysteresis="0.02")
    assert observer.evaluate(clock.now) == {"obs_move(v)": None}  # no sample yet
    observer.notify("sample", b'{"speed": 0.06}')
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": False}  # not above 0.07
    observer.notify("sample", b'{"speed": 0.08}')
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": True}
    observer.notify("sample", b'{"speed": 0.04}')  # above 0.03: still moving
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": True}
    observer.notify("sample", b'{"speed": 0.02}')
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": False}


def test_value_observer_debounce_counts_samples() -> None:
    clock = MockClock(100.0)
    observer = value_observer(clock, field="w.rpm", threshold="10", debounce="2")
    observer.notify("sample", b'{"w": {"rpm": 50}}')
    assert observer.evaluate(clock.now) == {"obs_move(v)": None}
    observer.notify("sample", b'{"w": {"rpm": 50}}')
    observer.notify("sample", b'{"w": {"rpm": 0}}')  # one low sample alone changes nothing
    observer.notify("sample", b'{"w": {"rpm": 50}}')
    assert observer.evaluate(clock.now) == {"obs_move(v)": True}


def test_value_observer_below_with_relative_size_and_vector_magnitude() -> None:
    clock = MockClock(100.0)
    observer = value_observer(
        clock, field="range", threshold="1.0", when="below", hysteresis_rel="0.1", magnitude="true"
    )
    observer.notify("sample", b'{"range": [0.6, 0.8]}')  # norm 1.0: not below 0.9
    assert observer.evaluate(clock.now) == {"obs_move(v)": False}
    observer.notify("sample", b'{"range": [0.3, 0.4]}')  # norm 0.5
    assert observer.evaluate(clock.now) == {"obs_move(v)": True}


def test_value_observer_goes_unknown_when_samples_go_stale() -> None:
    clock = MockClock(100.0)
    observer = value_observer(clock, threshold="1", stale_ms="200")
    observer.notify("sample", b"3.5")
    assert observer.evaluate(clock.now) == {"obs_move(v)": True}
    assert observer.evaluate(clock.advance(0.2)) == {"obs_move(v)": True}
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": None}
    observer.notify("sample", b"3.5")
    assert observer.evaluate(clock.now) == {"obs_move(v)": True}


def test_value_observer_skips_bad_samples_and_records_why_once() -> None:
    clock = MockClock(100.0)
    observer = value_observer(clock, field="speed", threshold="1")
    for payload in (b"not json", b'{"speed": "fast"}', b'{"other": 1}', b'{"speed": true}'):
        observer.notify("sample", payload)
    assert observer.evaluate(clock.now) == {"obs_move(v)": None}
    assert len(observer.problems) == 1 and "not JSON" in observer.problems[0]  # one run of them: said once


def test_extract_number_reads_nested_fields_and_list_indices() -> None:
    assert extract_number(b'{"a": {"b": [1, -2.5]}}', ("a", "b", "1"), magnitude=False) == -2.5
    assert extract_number(b"-4", (), magnitude=True) == 4.0
    with pytest.raises(ValueError, match="magnitude"):
        extract_number(b"[1, 2]", (), magnitude=False)


@pytest.mark.parametrize(
    "attributes, fragment",
    [
        ({"threshold": "1"}, "'atom'"),
        ({"atom": "obs_move(v)"}, "'threshold'"),
        ({"atom": "obs_move(v)", "threshold": "1", "when": "over"}, "not one of above, below"),
        ({"atom": "obs_move(v)", "threshold": "1", "hysteresis": "1", "hysteresis_rel": "0.1"}, "not both"),
        ({"atom": "obs_move(v)", "threshold": "1", "hysteresis": "-1"}, "negative"),
        ({"atom": "obs_move(v)", "threshold": "1", "magnitude": "maybe"}, "not true or false"),
    ],
)
def test_value_observer_rejects_bad_declarations(attributes: dict[str, str], fragment: str) -> None:
    with pytest.raises(ModelError, match=fragment):
        ValueObserver(declaration("value", connection="Odometry", **attributes), robot_model())
