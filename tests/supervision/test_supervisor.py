"""The supervisor's state machine with a fake clock: stable windows, repair, settle, findings."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mbd
from mbd.supervision import EventKind, EventLog, event_to_json, read_events
from mbd.supervision.supervisor import RECONNECT_GRACE, Phase, Supervisor
from mbd.supervision.window import StableWindow
from tests.budget import examples

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
ROBOT = mbd.load_model(MODELS / "robot.xml")
MSL = mbd.load_model(MODELS / "msl.xml")
SOFTWARE = frozenset(c for c in ROBOT.components)
MSL_SOFTWARE = frozenset(n for n, c in MSL.components.items() if c.type is None)
CONNECTIONS = [
    "CAN_1",
    "CAN_2",
    "CAN_3",
    "LaserScan",
    "MotionDelta",
    "SonarData",
    "KickerStatus",
    "ObjectMeasurement",
    "GoalPosition",
    "WorldState",
    "DriveCall",
    "KickCall",
    "ActionCall",
]


def healthy() -> dict[str, bool | None]:
    return {f"correct({c})": True for c in CONNECTIONS}


@dataclass
class Report:
    """What an executor's report carries that the supervisor reads."""

    started: tuple[str, ...]
    outcome: str = "repaired"
    restart_set: tuple[str, ...] = ()


def kinds(sup: Supervisor) -> list[str]:
    return [e.KIND.value for e in sup.events if e.KIND is not EventKind.OBSERVATION]


def phase(sup: Supervisor) -> Phase:
    """The supervisor's phase, read afresh (a call may have changed it)."""
    return sup.phase


def seed(**options: Any) -> Supervisor:
    return Supervisor(ROBOT, managed=SOFTWARE, stable=5.0, settle_for=2.0, **options)


def test_deadlocked_motion_is_diagnosed_only_after_five_stable_seconds_with_the_seed_window() -> None:
    sup = seed()
    assert sup.update(healthy(), 0.0) is None
    fault = healthy() | {"correct(MotionDelta)": False}
    assert sup.update(fault, 8.0) is None
    assert kinds(sup) == ["detection"]
    assert sup.update({}, 12.9) is None
    plan = sup.update({}, 13.0)
    assert plan is not None and list(plan.stop_order) == ["BE", "MO"] and list(plan.start_order) == ["MO", "BE"]
    assert kinds(sup) == ["detection", "diagnosis", "plan"]
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert [list(d) for d in diagnosis.diagnoses] == [["MO"]]  # type: ignore[attr-defined]
    assert sup.phase is Phase.REPAIRING
    assert sup.next_wakeup() is None  # no diagnosis while repairing


def test_repair_then_settle_then_recovered() -> None:
    sup = seed()
    fault = healthy() | {"correct(MotionDelta)": False}
    sup.update(fault, 0.0)
    assert sup.update({}, 5.0) is not None
    sup.update({"correct(WorldState)": False}, 6.0)  # restart turbulence while repairing
    assert kinds(sup).count("detection") == 1 and "diagnosis" in kinds(sup)
    sup.repair_done(6.5, Report(("MO", "BE")))
    assert sup.phase is Phase.SETTLING and sup.next_wakeup() == 8.5
    sup.update(healthy(), 7.0)  # consistent again: monitoring at once, recovery reported
    assert phase(sup) is Phase.MONITORING
    assert kinds(sup)[-1] == "recovered"


def test_the_adaptive_window_waits_for_the_slowest_observer_that_could_still_change() -> None:
    times = {a: 0.5 for a in healthy()} | {"correct(MotionDelta)": 3.0, "correct(WorldState)": 1.2}
    sup = Supervisor(ROBOT, managed=SOFTWARE, settle_times=times)
    sup.update(healthy(), 0.0)
    sup.update({"correct(MotionDelta)": False}, 10.0)
    # MotionDelta is false already (it cannot spread further); WorldState (1.2 s) still could
    assert sup.window.window(sup.snapshot()) == 1.2
    assert sup.update({}, 11.1) is None
    plan = sup.update({}, 11.21)
    assert plan is not None and plan.chosen == ("BE", "MO")


def test_a_changing_picture_restarts_the_stable_window() -> None:
    sup = seed()
    sup.update(healthy() | {"correct(MotionDelta)": False}, 0.0)
    sup.update({"correct(SonarData)": False}, 4.0)
    sup.update({}, 8.0)
    assert "diagnosis" not in kinds(sup)
    sup.update({}, 9.0)
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert diagnosis.at == 9.0


def hardware(drive: bool, wheels: bool, move: bool, obstacle: bool = False) -> dict[str, bool | None]:
    software: dict[str, bool | None] = {
        a: True for a in Supervisor(MSL).diagnoser.theory.index if a.startswith("correct")
    }
    return software | {
        "drive_command(m)": drive,
        "obs_wheels(w)": wheels,
        "obs_move(v)": move,
        "obs_obstacle(l)": obstacle,
    }


def carried_run(sup: Supervisor, seconds: float) -> None:
    """The robot carried: it moves without its wheels while a flapping command never lets the
    whole picture rest (a command that flips every 0.3 s, wheels that never follow)."""
    sup.update(hardware(False, False, False), 0.0)
    t, drive = 1.0, False
    sup.update(hardware(drive, False, True), t)
    while t < seconds:
        t = round(t + 0.3, 3)
        drive = not drive
        sup.update({"drive_command(m)": drive}, t)


def test_a_persistent_inconsistency_with_a_changing_picture_is_diagnosed_on_what_settled() -> None:
    sup = Supervisor(MSL, managed=MSL_SOFTWARE, settle_times={a: 0.6 for a in hardware(True, True, True)})
    carried_run(sup, 10.0)
    diagnoses = [e for e in sup.events if e.KIND is EventKind.DIAGNOSIS]
    assert len(diagnoses) == 1
    found = {tuple(d) for d in diagnoses[0].diagnoses}  # type: ignore[attr-defined]
    assert ("env",) in found
    assert "drive_command(m)" not in diagnoses[0].observations  # type: ignore[attr-defined]  # it never settled
    assert diagnoses[0].at <= 1.0 + 1.3


def test_the_seed_window_never_diagnoses_a_picture_that_keeps_changing() -> None:
    sup = Supervisor(MSL, managed=MSL_SOFTWARE, stable=5.0)
    carried_run(sup, 30.0)
    assert "diagnosis" not in kinds(sup)


def test_a_blocked_robot_is_a_finding_not_a_restart() -> None:
    sup = Supervisor(MSL, managed=MSL_SOFTWARE, settle_times={})
    sup.update(hardware(True, True, True), 0.0)
    sup.update({"obs_move(v)": False, "obs_obstacle(l)": True}, 5.0)
    assert sup.update({}, 7.0) is None
    assert kinds(sup)[-2:] == ["diagnosis", "finding"]
    finding = sup.events[-1]
    assert [list(d) for d in finding.diagnoses] == [["env"]]  # type: ignore[attr-defined]
    assert finding.observations["obs_obstacle(l)"] is True  # type: ignore[attr-defined]
    assert sup.phase is Phase.MONITORING
    sup.update({"obs_move(v)": True, "obs_obstacle(l)": False}, 9.0)  # the obstacle taken away
    assert kinds(sup)[-1] == "recovered"


def test_dry_run_plans_but_hands_out_nothing() -> None:
    sup = seed(dry_run=True)
    sup.update(healthy() | {"correct(LaserScan)": False, "correct(GoalPosition)": False}, 0.0)
    assert sup.update({}, 5.0) is None
    plan = next(e for e in sup.events if e.KIND is EventKind.PLAN)
    assert plan.dry_run and list(plan.start_order) == ["LASER", "GL", "BE"]  # type: ignore[attr-defined]
    assert sup.phase is Phase.MONITORING


def test_no_diagnosis_during_the_first_window_after_start_up() -> None:
    sup = Supervisor(ROBOT, managed=SOFTWARE, settle_times={a: 1.0 for a in healthy()})
    sup.update(healthy() | {"correct(MotionDelta)": False}, 100.0)
    assert sup.update({}, 100.5) is None
    assert sup.update({}, 101.0) is not None


def test_events_go_to_the_log_and_read_back_the_same(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    with EventLog(path) as log:
        sup = Supervisor(ROBOT, managed=SOFTWARE, stable=5.0, emit=log.append, epoch=1_700_000_000.0)
        sup.update(healthy() | {"correct(MotionDelta)": False}, 0.0)
        sup.update({}, 5.0)
        kept = log.events()
    assert [event_to_json(e) for e in read_events(path)] == [event_to_json(e) for e in kept]
    assert [e.KIND for e in kept if e.KIND is not EventKind.OBSERVATION] == [
        EventKind.DETECTION,
        EventKind.DIAGNOSIS,
        EventKind.PLAN,
    ]
    assert all(e.at >= 1_700_000_000.0 for e in kept)


def test_stable_window_against_a_brute_force_reading_of_its_rule() -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    atoms = ["a", "b", "c", "d"]

    @settings(deadline=None, max_examples=examples(200))
    @given(
        st.dictionaries(st.sampled_from(atoms), st.floats(0.0, 10.0), min_size=1),
        st.dictionaries(st.sampled_from(atoms), st.sampled_from([True, False, None]), min_size=1),
    )
    def check(times: dict[str, float], picture: dict[str, bool | None]) -> None:
        window = StableWindow(None, times, default=1.0)
        expected = 1.0
        candidates = [times.get(a, 1.0) for a, v in picture.items() if v is not False]
        if candidates:
            expected = max(candidates)
        assert window.window(picture) == expected
        assert StableWindow(5.0, times).window(picture) == 5.0

    check()


def test_outputs_gone_stale_while_the_stack_was_silent_are_no_settled_evidence_after_the_hold() -> None:
    """The loop only records what it sees while the stack is silent (Supervisor.observe), then
    holds when it answers again: the outputs that went false must be seen false for a whole window
    after the hold, which lasts until the picture is whole and consistent (the services
    reconnected) or RECONNECT_GRACE ran out; outputs that come back meanwhile are no fault."""
    settle = {a: 0.6 for a in hardware(True, True, True)}
    sup = Supervisor(MSL, managed=MSL_SOFTWARE, settle_times=settle)
    sup.update(hardware(False, False, False), 0.0)
    stale = {"correct(WorldState)": False, "correct(Action)": False}
    sup.update(stale, 1.0)  # the hub stopped, not yet noticed (the probe's grace): judged
    sup.observe({"correct(LaserScan)": False}, 2.0)  # noticed: recorded, never judged
    sup.hold(21.0)  # it answers again
    window = sup.window.longest()
    for t in (21.0 + window, 21.0 + window + 0.05):
        assert sup.update({}, t) is None
    assert EventKind.DIAGNOSIS not in [e.KIND for e in sup.events]
    sup.update(
        {"correct(WorldState)": True, "correct(Action)": True, "correct(LaserScan)": True}, 21.0 + window + 0.3
    )  # the services are back
    assert sup.phase is Phase.MONITORING  # back at once: the picture is whole and consistent
    sup.update({}, 30.0)
    assert EventKind.DIAGNOSIS not in [e.KIND for e in sup.events]
    # the same outputs still false a whole window after the hold: a fault, diagnosed as usual
    other = Supervisor(MSL, managed=MSL_SOFTWARE, settle_times=settle)
    other.update(hardware(False, False, False), 0.0)
    other.update(stale, 1.0)
    other.hold(21.0)
    t = 21.0
    while t < 40.0 and other.update({}, t) is None:
        t = round(t + 0.05, 3)
    assert [list(d) for d in next(e for e in other.events if e.KIND is EventKind.DIAGNOSIS).diagnoses] == [["WM"]]  # type: ignore[attr-defined]
    assert t >= 21.0 + window + RECONNECT_GRACE + 0.6  # the services had their time to come back
