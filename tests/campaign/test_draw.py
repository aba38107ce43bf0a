"""The campaign's schedule: seeded, exact in its count of faults, and covering the mix."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.models.reader import load_model
from mbd.robot.campaign.checks import strong_closure
from mbd.robot.campaign.draw import (
    ALL_KINDS,
    HARDWARE_KINDS,
    MODES,
    SOFTWARE_KINDS,
    SUPERVISOR,
    draw_schedule,
    fault_count,
    parse_kinds,
)
from mbd.robot.launcher.stack import DEFAULT_MODEL
from tests.budget import examples

MODEL = load_model(DEFAULT_MODEL)
CLOSURE = strong_closure(MODEL)
COMPONENTS = ["CAN", "MO", "SO", "KI", "LASER", "OT", "ME", "GL", "WM", "BE", "PL"]
HARDWARE = {"encoder-hang": "w", "blocked": "env"}


def draw(faults: int, seed: int, kinds=ALL_KINDS):
    return draw_schedule(faults, seed, kinds, COMPONENTS, HARDWARE, CLOSURE)


def test_the_same_seed_draws_the_same_schedule_and_another_seed_another() -> None:
    assert draw(50, 1) == draw(50, 1)
    assert draw(50, 1) != draw(50, 2)


@settings(max_examples=examples(60), deadline=None)
@given(faults=st.integers(1, 80), seed=st.integers(0, 2**32))
def test_a_schedule_holds_exactly_the_faults_asked_for(faults: int, seed: int) -> None:
    schedule = draw(faults, seed)
    assert fault_count(schedule) == faults
    assert all(e.mode in MODES for e in schedule)


def test_a_campaign_of_fifty_covers_every_mode_and_every_kind() -> None:
    schedule = draw(50, 1)
    modes = {e.mode for e in schedule}
    assert modes == set(MODES)
    kinds = {f.kind for e in schedule for f in e.faults}
    assert kinds == set(ALL_KINDS)
    kills = sum(1 for e in schedule for f in e.faults if f.kind == SUPERVISOR)
    assert 5 <= kills <= 7  # about one in eight


def test_a_small_campaign_still_kills_the_supervisor_in_the_middle_of_a_repair() -> None:
    for seed in range(20):
        schedule = draw(4, seed)
        assert [e.mode for e in schedule].count("supervisor-mid-repair") == 1
        mid = next(e for e in schedule if e.mode == "supervisor-mid-repair")
        assert mid.faults[0].kind in SOFTWARE_KINDS and mid.faults[1].kind == SUPERVISOR


@settings(max_examples=examples(40), deadline=None)
@given(seed=st.integers(0, 2**32))
def test_pairs_and_faults_during_a_repair_are_software_faults_on_separate_components(seed: int) -> None:
    for episode in draw(60, seed):
        kinds = [f.kind for f in episode.faults]
        if episode.mode in ("pair", "during-repair"):
            assert all(k in SOFTWARE_KINDS for k in kinds)
            first, second = episode.faults
            assert first.target != second.target
        if episode.mode == "during-repair":  # outside the first fault's restart set, and the first outside its
            first, second = episode.faults
            assert second.target not in CLOSURE[first.target]
            assert first.target not in CLOSURE[second.target]
        if any(k in HARDWARE_KINDS for k in kinds):
            assert episode.mode == "alone" and episode.faults[0].target == HARDWARE[kinds[0]]


def test_only_the_kinds_asked_for_are_drawn() -> None:
    schedule = draw(30, 5, ("kill", "supervisor"))
    assert {f.kind for e in schedule for f in e.faults} == {"kill", "supervisor"}
    only_supervisor = draw(3, 5, ("supervisor",))
    assert [e.mode for e in only_supervisor] == ["supervisor"] * 3


def test_kinds_are_checked_and_an_empty_campaign_refused() -> None:
    assert parse_kinds("kill, deadlock,kill") == ("kill", "deadlock")
    with pytest.raises(ValueError, match="unknown fault kind 'explode'"):
        parse_kinds("kill,explode")
    with pytest.raises(ValueError, match="names no fault kind"):
        parse_kinds(" , ")
    with pytest.raises(ValueError):
        draw(0, 1)
    with pytest.raises(ValueError, match="no fault can be drawn"):
        draw_schedule(3, 1, ("kill",), [], {}, {})
