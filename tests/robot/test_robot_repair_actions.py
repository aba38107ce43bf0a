"""Hardware repair on the real stack (seed Section 7.2): a hung encoder is diagnosed {w}, the plan is
the model's reset-encoders action, the executor carries it out through MO's ResetEncoders query
over Zenoh, and the encoder observation is healthy again."""

from __future__ import annotations

import pytest

import mbd
from mbd.events import Action, Event, Repair, RepairStarted
from mbd.models.reader import load_model
from mbd.observers.session import open_session
from mbd.repair import RepairExecutor, RepairHistory, parse_policy, plan_repair
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

from .robot_watch import Watch

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MODEL = load_model(DEFAULT_MODEL)
HARDWARE = ("drive_command(m)", "obs_wheels(w)", "obs_move(v)")


def test_a_hung_encoder_is_diagnosed_planned_as_an_encoder_reset_and_healthy_after_it(
    stack: Stack, watch: Watch, tmp_path
) -> None:
    watch.wait_for(lambda v: v.get("drive_command(m)") is True and v.get("obs_move(v)") is True, timeout=15.0)
    inject("encoder-hang", "w", endpoint=stack.endpoint)
    values = watch.wait_for(lambda v: v.get("obs_wheels(w)") is False and v.get("obs_move(v)") is True, timeout=8.0)
    observed = {a: values[a] for a in HARDWARE if values.get(a) is not None}
    result = mbd.Diagnoser(MODEL).diagnose(observed)
    assert result.diagnoses == [["w"]]
    session = open_session(connect=[stack.endpoint], role="supervisor")
    try:
        control = ZenohProcessControl(session)
        events: list[Event] = []
        executor = RepairExecutor(
            control, parse_policy(MODEL), RepairHistory(tmp_path / "h.jsonl"), on_event=events.append
        )
        plan = plan_repair(MODEL, result.diagnoses, managed=executor.managed())
        assert plan.stop_order == () and plan.start_order == () and plan.findings == ()
        assert [(a.component, a.action) for a in plan.actions] == [("w", "reset-encoders")]
        pids = {s.component: s.pids for s in control.statuses()}
        report = executor.execute(plan)
        assert report.outcome == "repaired" and report.stopped == [] and report.started == []
        assert [type(e) for e in events] == [RepairStarted, Action, Repair]
        action = events[1]
        assert isinstance(action, Action)
        assert (action.component, action.action, action.outcome) == ("w", "reset-encoders", "done")
        assert {s.component: s.pids for s in control.statuses()} == pids  # no process was restarted
    finally:
        session.close()
    values = watch.wait_for(lambda v: v.get("obs_wheels(w)") is True, timeout=8.0)
    assert values.get("obs_wheels(w)") is True
    assert mbd.Diagnoser(MODEL).diagnose({a: values[a] for a in HARDWARE if values.get(a) is not None}).consistent
