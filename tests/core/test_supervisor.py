"""The supervisor's loop with a fake clock: stable window, repair, settle, recovery."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mbd
from mbd.supervisor import MONITORING, REPAIRING, SETTLING, Supervisor

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
CONNECTIONS = ["CAN_1", "CAN_2", "CAN_3", "LaserScan", "MotionDelta", "SonarData", "KickerStatus",
               "ObjectMeasurement", "GoalPosition", "WorldState", "DriveCall", "KickCall", "ActionCall"]


def healthy() -> dict[str, bool]:
    return {f"correct({c})": True for c in CONNECTIONS}


@dataclass
class RecordingExecutor:
    """Stands in for the process executor (pure logic under test)."""

    plans: list[Any] = field(default_factory=list)

    def execute(self, plan: Any) -> Any:
        self.plans.append(plan)

        @dataclass
        class Report:
            outcome: str = "repaired"
            stopped: tuple[str, ...] = tuple(plan.stop_order)
            started: tuple[str, ...] = tuple(plan.start_order)
            failed: tuple[str, ...] = ()
            started_at: float = 0.0
            done_at: float = 0.0

        return Report()


def supervisor(executor: Any = None) -> Supervisor:
    return Supervisor(mbd.load_model(MODELS / "robot.xml"), executor, stable_for=5.0, settle_for=2.0, threaded=False)


def test_deadlocked_motion_is_diagnosed_only_after_five_stable_seconds() -> None:
    executor = RecordingExecutor()
    sup = supervisor(executor)
    sup.update(healthy(), now=0.0)
    fault = healthy() | {"correct(MotionDelta)": False}
    sup.update(fault, now=8.0)
    assert [e.kind for e in sup.events] == ["detection"]
    assert sup.events[0].data["observations"] == {"correct(MotionDelta)": False}
    sup.update(fault, now=12.9)
    assert [e.kind for e in sup.events] == ["detection"]
    sup.update(fault, now=13.0)
    kinds = [e.kind for e in sup.events]
    assert kinds == ["detection", "diagnosis", "plan", "repair"]
    assert sup.events[1].data["diagnoses"] == [["MO"]]
    plan = executor.plans[0]
    assert list(plan.stop_order) == ["BE", "MO"] and list(plan.start_order) == ["MO", "BE"]
    assert sup.phase == SETTLING


def test_observations_during_settling_are_ignored_then_recovery_is_reported() -> None:
    sup = supervisor(RecordingExecutor())
    fault = healthy() | {"correct(MotionDelta)": False}
    sup.update(fault, now=0.0)
    sup.update(fault, now=5.0)
    assert sup.phase == SETTLING
    sup.update(fault | {"correct(WorldState)": False}, now=6.0)  # restart turbulence
    assert [e.kind for e in sup.events].count("detection") == 1
    sup.update(healthy(), now=7.5)
    assert sup.phase == MONITORING
    assert sup.events[-1].kind == "recovered"


def test_a_changing_picture_restarts_the_stable_window() -> None:
    sup = supervisor(RecordingExecutor())
    sup.update(healthy() | {"correct(MotionDelta)": False}, now=0.0)
    sup.update(healthy() | {"correct(MotionDelta)": False, "correct(SonarData)": False}, now=4.0)
    sup.update(healthy() | {"correct(MotionDelta)": False, "correct(SonarData)": False}, now=8.0)
    assert "diagnosis" not in [e.kind for e in sup.events]
    sup.update(healthy() | {"correct(MotionDelta)": False, "correct(SonarData)": False}, now=9.0)
    diagnosis = next(e for e in sup.events if e.kind == "diagnosis")
    assert diagnosis.at == 9.0


def test_without_executor_the_supervisor_only_diagnoses() -> None:
    sup = supervisor(None)
    fault = healthy() | {"correct(LaserScan)": False, "correct(GoalPosition)": False}
    sup.update(fault, now=0.0)
    sup.update(fault, now=5.0)
    assert [e.kind for e in sup.events] == ["detection", "diagnosis"]
    assert sup.events[1].data["diagnoses"] == [["LASER"]]
    assert sup.phase == MONITORING
    assert sup.phase != REPAIRING
