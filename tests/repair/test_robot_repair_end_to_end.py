"""From observations to restarted processes on the robot model with its repair policy and launch file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mbd
from mbd.events import Escalation, Event
from mbd.repair import LocalProcessControl, RepairExecutor, RepairHistory, parse_launch_specs, parse_policy, plan_repair
from mbd.testing import MockClock

from .helpers import gone

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

SAM = Path(__file__).resolve().parents[2] / "sam_models"


def test_deadlocked_mo_is_repaired_end_to_end_and_the_history_remembers_it(tmp_path):
    model = mbd.load_model(str(SAM / "robot_repair.xml"))
    policy = parse_policy(model)
    observations = json.loads((SAM / "obs" / "mo_deadlock.json").read_text())["observations"]
    result = mbd.Diagnoser(model).diagnose(observations)
    history = RepairHistory(tmp_path / "history.json")
    plan = plan_repair(model, result.diagnoses, history)
    events: list[Event] = []
    with LocalProcessControl(parse_launch_specs(model)) as control:
        for name in model.components:
            control.start(name)
        for name in model.components:
            assert control.wait_ready(name, 10), name
        before = {name: set(control.status(name).pids) for name in model.components}
        assert len(before["OT"]) == 2  # a component with two processes
        report = RepairExecutor(control, policy, history, on_event=events.append).execute(plan)
        assert report.outcome == "repaired"
        assert [e.kind.value for e in events] == ["repair-started", "repair"]
        steps = [(e.kind, e.component) for e in report.steps if e.component is not None]
        assert steps == [
            ("stop", "BE"),
            ("stopped", "BE"),
            ("stop", "MO"),
            ("stopped", "MO"),
            ("start", "MO"),
            ("ready", "MO"),
            ("start", "BE"),
            ("ready", "BE"),
        ]
        for name in model.components:
            now = set(control.status(name).pids)
            assert (now.isdisjoint(before[name])) == (name in ("BE", "MO")), name
        for pid in before["MO"] | before["BE"]:
            assert gone(pid)
        all_pids = [pid for name in model.components for pid in control.status(name).pids]
    for pid in all_pids:
        assert gone(pid)
    # a supervisor restarted now would not try {BE, MO} blindly
    again = plan_repair(model, result.diagnoses, RepairHistory(tmp_path / "history.json"))
    assert again.all_tried


def test_the_model_files_budget_for_mo_escalates_once_and_stops_the_drive_side(tmp_path):
    model = mbd.load_model(str(SAM / "robot_repair.xml"))
    policy = parse_policy(model)  # MO: 3 restarts within 60 s; safe action stops BE and MO
    specs = [s for s in parse_launch_specs(model) if s.component in ("MO", "BE", "CAN")]
    clock = MockClock(0.0)
    events: list[Event] = []
    plan = plan_repair(model, [["MO"]])
    with LocalProcessControl(specs) as control:
        executor = RepairExecutor(control, policy, None, clock, events.append)
        outcomes = []
        for _ in range(5):
            outcomes.append(executor.execute(plan).outcome)
            clock.now += 5.0
        assert outcomes == ["repaired", "repaired", "repaired", "escalated", "refused"]
        assert [e.component for e in events if isinstance(e, Escalation)] == ["MO"]
        (escalation,) = [e for e in events if e.kind.value == "escalation"]
        assert isinstance(escalation, Escalation)
        assert list(escalation.components_acted) == ["BE", "MO"]
        assert control.status("MO").state == "failed" and control.status("BE").state == "stopped"
