"""The live view's state, fed the events of a supervised run: what colour each component gets."""

from __future__ import annotations

from pathlib import Path

import mbd
from mbd.events import (
    Detection,
    Diagnosis,
    Escalation,
    Observation,
    Plan,
    Recovered,
    Repair,
    RepairStarted,
    Started,
)
from mbd.web.state import ComponentState, ViewState

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
T0 = 1_800_000_000.0


def robot_view(**options: int) -> ViewState:
    view = ViewState(mbd.load_model(str(MODELS / "robot.xml")), **options)
    view.apply(Started(T0, model="robot"))
    for connection in view.model.connections:
        view.apply(Observation(T0 + 0.1, atom=f"correct({connection})", value=True))
    return view


def test_a_deadlocked_mo_goes_suspected_diagnosed_restarting_running() -> None:
    view = robot_view()
    seen = []
    view.apply(Observation(T0 + 8.0, atom="correct(MotionDelta)", value=False))
    message = view.apply(Detection(T0 + 8.0, observations={"correct(MotionDelta)": False}))
    assert message["components"] == {"MO": {"state": "suspected", "since": T0 + 8.0}}  # the only conflict: {MO}
    seen.append(view.state_of("MO"))
    message = view.apply(
        Diagnosis(
            T0 + 13.0,
            diagnoses=(("MO",),),
            conflicts=(("MO",),),
            observations={"correct(MotionDelta)": False, "correct(CAN_1)": True},
        )
    )
    seen.append(view.state_of("MO"))
    [why] = message["event"]["explanation"]
    assert why["components"] == ["MO"] and "MotionDelta is an output of MO with input CAN_1" in why["summary"]
    view.apply(
        Plan(T0 + 13.0, diagnoses=(("MO",),), chosen=("BE", "MO"), stop_order=("BE", "MO"), start_order=("MO", "BE"))
    )
    view.apply(RepairStarted(T0 + 13.1, attempt="a", stop_order=("BE", "MO"), start_order=("MO", "BE")))
    seen.append(view.state_of("MO"))
    assert view.state_of("BE") is ComponentState.RESTARTING
    view.apply(Repair(T0 + 14.5, attempt="a", outcome="repaired", stopped=("BE", "MO"), started=("MO", "BE")))
    seen.append(view.state_of("MO"))
    assert seen == [
        ComponentState.SUSPECTED,
        ComponentState.DIAGNOSED,
        ComponentState.RESTARTING,
        ComponentState.RUNNING,
    ]
    assert {view.state_of(n) for n in view.components} == {ComponentState.RUNNING}


def test_an_unobserved_can_makes_can_and_mo_suspects_and_the_diagnosis_keeps_both() -> None:
    view = ViewState(mbd.load_model(str(MODELS / "robot.xml")))
    view.apply(Observation(T0, atom="correct(MotionDelta)", value=False))
    view.apply(Detection(T0, observations={"correct(MotionDelta)": False}))
    assert {n for n, (s, _) in view.components.items() if s is ComponentState.SUSPECTED} == {"CAN", "MO"}
    view.apply(Diagnosis(T0 + 5, diagnoses=(("CAN",), ("MO",)), conflicts=(("CAN", "MO"),)))
    assert view.state_of("CAN") is view.state_of("MO") is ComponentState.DIAGNOSED


def test_suspects_outside_the_diagnoses_are_running_again() -> None:
    view = robot_view()
    view.apply(Observation(T0 + 1, atom="correct(MotionDelta)", value=False))
    view.apply(Observation(T0 + 1, atom="correct(CAN_1)", value=None))  # unknown again: CAN is a suspect too
    view.apply(Detection(T0 + 1, observations={"correct(MotionDelta)": False}))
    assert view.state_of("CAN") is ComponentState.SUSPECTED
    view.apply(Diagnosis(T0 + 6, diagnoses=(("MO",),), conflicts=(("CAN", "MO"),)))
    assert view.state_of("CAN") is ComponentState.RUNNING and view.state_of("MO") is ComponentState.DIAGNOSED


def test_a_failed_start_is_stopped_and_a_spent_budget_escalated() -> None:
    view = robot_view()
    view.apply(RepairStarted(T0 + 1, attempt="a", stop_order=("BE", "MO"), start_order=("MO", "BE")))
    view.apply(Repair(T0 + 3, attempt="a", outcome="failed", stopped=("BE", "MO"), started=("MO",), failed=("BE",)))
    assert view.state_of("MO") is ComponentState.RUNNING and view.state_of("BE") is ComponentState.STOPPED
    view.apply(Escalation(T0 + 4, component="BE", safe_action="stop", components_acted=("BE", "PL")))
    assert view.state_of("BE") is ComponentState.ESCALATED and view.state_of("PL") is ComponentState.STOPPED
    view.apply(Recovered(T0 + 9))
    assert view.state_of("BE") is ComponentState.ESCALATED  # a recovery does not undo an escalation


def test_the_view_holds_a_bounded_number_of_events_and_history() -> None:
    view = robot_view(event_limit=50, history_limit=10)
    for n in range(400):
        view.apply(Observation(T0 + 1 + n, atom="correct(MotionDelta)", value=n % 2 == 0))
    snapshot = view.snapshot()
    assert len(snapshot["events"]) == 50 and snapshot["limits"] == {"events": 50, "history": 10}
    assert len(snapshot["observations"]["correct(MotionDelta)"]["history"]) == 10
    assert snapshot["events"][-1]["seq"] == view.seq
    assert snapshot["observations"]["correct(MotionDelta)"]["components"] == ["MO"]


def test_events_name_the_components_they_are_about_for_the_filter() -> None:
    view = robot_view()
    message = view.apply(Detection(T0 + 1, observations={"correct(MotionDelta)": False, "correct_processes(BE)": True}))
    assert message["event"]["components_named"] == ["BE", "MO"]
    message = view.apply(RepairStarted(T0 + 2, attempt="a", stop_order=("BE", "MO"), start_order=("MO", "BE")))
    assert message["event"]["components_named"] == ["BE", "MO"]


def test_a_passing_inconsistency_clears_the_suspects_without_a_diagnosis() -> None:
    view = robot_view()
    view.apply(Observation(T0 + 1, atom="correct(MotionDelta)", value=False))
    view.apply(Detection(T0 + 1, observations={"correct(MotionDelta)": False}))
    assert view.state_of("MO") is ComponentState.SUSPECTED
    message = view.apply(Observation(T0 + 1.5, atom="correct(MotionDelta)", value=True))
    assert message["components"] == {"MO": {"state": "running", "since": T0 + 1.5}}


def test_the_view_says_escalated_with_the_reason_until_the_operator_acknowledges() -> None:
    from mbd.events import Acknowledged, RepairRefused

    view = ViewState(mbd.load_model(str(MODELS / "robot.xml")))
    view.apply(Started(T0, model="robot", escalated="restart budget of the stack spent: 10 restarts within 600 s"))
    assert view.snapshot()["escalated"].startswith("restart budget of the stack spent")
    view.apply(Acknowledged(T0 + 1, by="mbd history reset"))
    assert view.snapshot()["escalated"] == ""
    reason = "restart budget of the stack spent: 3 restarts within 60 s, since ...; acknowledge with: mbd history reset"
    message = view.apply(RepairRefused(T0 + 2, chosen=("CAN",), reason=reason, budget="the stack"))
    assert message["escalated"] == reason and view.snapshot()["escalated"] == reason
    assert message["event"]["components_named"] == ["CAN"]
    view.apply(Acknowledged(T0 + 3, by="a query", detail=reason))
    assert view.snapshot()["escalated"] == ""
    view.apply(Escalation(T0 + 4, component="", safe_action="stop", detail="restart budget of the stack spent"))
    assert view.snapshot()["escalated"] == "restart budget of the stack spent"
