"""The fleet view's rule (healthy, unhealthy, unknown) against a brute force on random histories."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.fleet.state import HEALTHY, UNHEALTHY, UNKNOWN, FleetState, robot_of
from tests.budget import examples

STALE = 3.0

step = st.tuples(
    st.floats(min_value=0.0, max_value=2.5),  # seconds since the previous input
    st.sampled_from(["r1", "r2"]),
    st.sampled_from(["alive", "gone", "healthy", "unhealthy", "stopped", "diagnosis", "expire", "garbled"]),
)


def feed(state: FleetState, robot: str, what: str, now: float) -> list[Any]:
    if what in ("alive", "gone"):
        return state.alive(robot, what == "alive", now)
    if what in ("healthy", "unhealthy"):
        payload = json.dumps({"at": now, "healthy": what == "healthy", "phase": "monitoring", "reason": what})
        return state.status(robot, payload, now)
    if what == "stopped":
        return state.event(robot, json.dumps({"kind": "stopped", "at": now}), now)
    if what == "diagnosis":
        return state.event(robot, json.dumps({"kind": "diagnosis", "at": now, "diagnoses": [["WM"]]}), now)
    if what == "garbled":
        return state.status(robot, b"\xff not json", now) + state.event(robot, "[1, 2", now)
    return state.expire(now)


def brute(history: list[tuple[float, str, str]], robot: str, now: float) -> str:
    """The health by reading the whole history again: the last token, the last status since the last clear."""
    live = False
    status: tuple[float, bool] | None = None
    for at, who, what in history:
        if who != robot:
            continue
        if what in ("alive", "gone"):
            live = what == "alive"
        if what in ("gone", "stopped"):
            status = None
        if what in ("healthy", "unhealthy"):
            status = (at, what == "healthy")
    if not live or status is None or now - status[0] > STALE:
        return UNKNOWN
    return HEALTHY if status[1] else UNHEALTHY


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(step, max_size=40))
def test_the_shown_health_is_the_brute_force_rule_after_every_input(steps: list[tuple[float, str, str]]) -> None:
    state = FleetState(stale=STALE)
    history: list[tuple[float, str, str]] = []
    now = 0.0
    shown = {"r1": UNKNOWN, "r2": UNKNOWN}
    for delta, robot, what in steps:
        now += delta
        history.append((now, robot, what))
        changed = feed(state, robot, what, now)
        if what != "expire":
            changed += state.expire(now)
        for name in ("r1", "r2"):
            expected = brute(history, name, now)
            view = state.view(name)
            assert (view.health if view is not None else UNKNOWN) == expected
            if expected != shown[name]:  # every change of health is one line
                assert [v.health for v in changed if v.robot == name][-1] == expected
            shown[name] = expected


def test_a_supervisor_silent_for_longer_than_stale_is_unknown_not_healthy() -> None:
    state = FleetState(stale=3.0)
    state.alive("r1", True, 0.0)
    [view] = state.status("r1", json.dumps({"healthy": True, "phase": "monitoring"}), 0.5)
    assert view.health == HEALTHY
    assert state.expire(3.4) == []
    [view] = state.expire(3.6)
    assert view.health == UNKNOWN and "silent" in view.reason
    assert state.expire(10.0) == []  # silence going on is not a new line


def test_diagnoses_repairs_and_findings_are_kept_with_the_live_view_link() -> None:
    state = FleetState()
    state.alive("r2", True, 0.0)
    state.status(
        "r2",
        json.dumps(
            {
                "healthy": False,
                "phase": "repairing",
                "reason": "supervisor repairing",
                "live_view": "http://127.0.0.1:8080/",
            }
        ),
        0.1,
    )
    state.event("r2", json.dumps({"kind": "diagnosis", "diagnoses": [["WM"], ["MO", "CAN"]]}), 0.2)
    state.event("r2", json.dumps({"kind": "repair", "outcome": "repaired"}), 0.3)
    state.event("r2", json.dumps({"kind": "finding", "diagnoses": [["env"]]}), 0.4)
    view = state.view("r2")
    assert view is not None
    record = view.to_json(123.0)
    assert record["robot"] == "r2" and record["health"] == UNHEALTHY and record["phase"] == "repairing"
    assert record["diagnosis"] == [["WM"], ["CAN", "MO"]]
    assert record["repairs"] == 1 and record["last_repair"] == "repaired"
    assert record["findings"] == [[["env"]]]
    assert record["live_view"] == "http://127.0.0.1:8080/" and record["at"] == 123.0


def test_a_status_without_a_verdict_is_ignored() -> None:
    state = FleetState()
    assert state.status("r1", json.dumps({"phase": "monitoring"}), 0.0) == []
    assert state.status("r1", json.dumps([True]), 0.0) == []
    assert state.view("r1") is None


def test_the_robot_is_the_namespace_of_the_key() -> None:
    assert robot_of("r1/robot/supervisor/status", "robot/supervisor/status") == "r1"
    assert robot_of("robot/supervisor/status", "robot/supervisor/status") is None
    assert robot_of("a/b/robot/supervisor/status", "robot/supervisor/status") is None
