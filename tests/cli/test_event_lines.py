"""The event lines of ``mbd supervise`` and ``mbd demo``: words, no empty lists, no tuples, no attempt ids."""

from __future__ import annotations

import re

from mbd.cli.event_lines import EventLines, describe
from mbd.events import (
    Action,
    Detection,
    Diagnosis,
    Finding,
    Plan,
    Recovered,
    Repair,
    RepairStarted,
    Started,
    TestStarted,
)

PYTHONISMS = re.compile(r"\(\s*'|\[\s*'|\(\)|\[\]|=False|=True|\b[0-9a-f]{12}\b|, ,|: ,| ,")


def _clean(line: str) -> str:
    assert not PYTHONISMS.search(line), line
    return line


def test_a_hung_encoder_reset_names_its_action_and_no_empty_restart_lists() -> None:
    lines = EventLines()
    plan = Plan(
        1.0,
        diagnoses=(("w",),),
        chosen=("w",),
        actions=({"component": "w", "action": "reset-encoders", "kind": "query"},),
    )
    shown = [
        _clean(lines.line(e))
        for e in (
            Detection(0.5, observations={"obs_wheels(w)": False}),
            Diagnosis(1.0, diagnoses=(("w",),)),
            plan,
            RepairStarted(1.1, "c1c7ec269b37", (), ()),
            Action(1.2, "w", "reset-encoders", "done", "robot/motion/reset_encoders answered ok"),
            Repair(1.3, "c1c7ec269b37", "repaired", (), (), (), 1.1, 1.3),
            Recovered(1.5),
        )
    ]
    assert shown == [
        "detected: obs_wheels(w)=false",
        "diagnosis: {w}",
        "plan: reset-encoders w",
        "repair started: reset-encoders w",
        "reset-encoders w: done (robot/motion/reset_encoders answered ok)",
        "repair repaired: reset-encoders w",
        "recovered: the observations agree with the model again",
    ]


def test_a_software_repair_says_its_restarts_in_plan_order_and_no_attempt_id() -> None:
    lines = EventLines()
    plan = Plan(1.0, diagnoses=(("MO",),), chosen=("MO", "BE"), stop_order=("BE", "MO"), start_order=("MO", "BE"))
    assert lines.line(plan) == "plan: stop BE MO, start MO BE"
    assert _clean(lines.line(RepairStarted(1.1, "a1b2c3d4e5f6", ("BE", "MO"), ("MO", "BE")))) == (
        "repair started: stopping BE MO, then starting MO BE"
    )
    assert lines.line(Repair(2.0, "a1b2c3d4e5f6", "repaired", ("BE", "MO"), ("MO", "BE"))) == (
        "repair repaired: stopped BE MO, started MO BE"
    )


def test_restarts_that_came_up_in_another_order_than_planned_are_said_to_be_in_readiness_order() -> None:
    plan = Plan(1.0, stop_order=("BE", "WM", "GL"), start_order=("GL", "WM", "BE"))
    line = describe(Repair(2.0, "x", "repaired", ("BE", "WM", "GL"), ("WM", "GL", "BE")), plan)
    assert line == "repair repaired: stopped BE WM GL, started WM GL BE (in the order they became ready)"
    assert "readiness" not in describe(Repair(2.0, "x", "repaired", ("BE",), ("BE",)), Plan(1.0, start_order=("BE",)))


def test_true_hardware_predicates_are_circumstances_not_detections() -> None:
    line = describe(
        Detection(1.0, observations={"drive_command(m)": True, "obs_move(v)": False, "obs_obstacle(l)": True})
    )
    assert line == "detected: obs_move(v)=false, while drive_command(m)=true, obs_obstacle(l)=true"
    passing = describe(Detection(1.0, observations={"drive_command(m)": True, "obs_move(v)": True}))
    assert passing == "inconsistent: drive_command(m)=true, obs_move(v)=true (a diagnosis waits for a stable picture)"


def test_every_kind_has_a_line_without_python_reprs() -> None:
    assert _clean(describe(Started(1.0, model="/a/b/msl.xml", pid=12, stable="auto", stack="0329d793f8781255"))) == (
        "supervisor started: model msl.xml, stable window auto, stack 0329d793f8781255"
    )
    assert describe(Finding(1.0, diagnoses=(("env",),))) == "finding: {env}"
    assert describe(Plan(1.0)) == "plan: nothing to do"
    tested = describe(
        TestStarted(
            1.0,
            test="kick",
            reveals=("kicked(ball)",),
            diagnoses=(("KI",), ("CAN",)),
            probabilities=(0.5, 0.5),
            entropy=1.0,
        )
    )
    assert "('" not in tested and "{KI} or {CAN}" in tested
