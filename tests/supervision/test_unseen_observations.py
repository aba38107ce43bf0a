"""An observation never seen is unknown, unknown is never healthy, and ``recovered`` needs every
observation the repaired components affect to have been seen correct since the repair."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from hypothesis import given, settings
from hypothesis import strategies as st

import mbd
from mbd.supervision import EventKind, EventLog
from mbd.supervision.loop import SupervisorLoop
from mbd.supervision.supervisor import Supervisor
from tests.budget import examples

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
ROBOT = mbd.load_model(MODELS / "robot.xml")
SOFTWARE = frozenset(ROBOT.components)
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
ATOMS = [f"correct({c})" for c in CONNECTIONS]


@dataclass
class Change:
    atom: str
    value: bool | None


class Source:
    """Reports what the test tells it to; observes every atom with a settle time of 1 s."""

    def __init__(self) -> None:
        self.pending: list[Change] = []

    def step(self, now: float | None = None) -> Sequence[Any]:
        out, self.pending = self.pending, []
        return out

    def known(self) -> Mapping[str, bool]:
        return {}

    def settle_times(self) -> Mapping[str, float]:
        return {atom: 1.0 for atom in ATOMS}

    def shutdown(self) -> None:
        pass


@dataclass
class Report:
    started: tuple[str, ...]
    restart_set: tuple[str, ...] = ()
    outcome: str = "completed"


@settings(max_examples=examples(60), deadline=None)
@given(seen=st.sets(st.sampled_from(ATOMS)), at=st.floats(0.0, 3.0))
def test_health_is_never_true_while_an_observation_is_unseen_or_younger_than_its_settle_time(
    seen: set[str],
    at: float,
) -> None:
    source = Source()
    sup = Supervisor(ROBOT, managed=SOFTWARE, settle_times=source.settle_times())
    loop = SupervisorLoop(sup, source, EventLog(), clock=lambda: at)
    source.pending = [Change(a, True) for a in sorted(seen)]
    loop.step(0.0)
    verdict = loop.health()
    # brute force: healthy exactly when every atom was reported and its settle time has passed
    expected = seen == set(ATOMS) and at >= 1.0
    assert verdict.healthy == expected, verdict
    if not expected:
        assert verdict.unknown


def test_a_resumed_repair_is_not_recovered_before_the_repaired_components_are_seen_correct() -> None:
    sup = Supervisor(ROBOT, managed=SOFTWARE, stable=1.0, settle_for=0.5, settle_times={a: 1.0 for a in ATOMS})
    seen_so_far = {a: True for a in ATOMS if a not in ("correct(MotionDelta)", "correct(DriveCall)")}
    sup.update(seen_so_far, 0.0)  # a new supervisor: the motion's observations not seen yet
    from mbd.supervision.supervisor import Phase

    sup.phase = Phase.REPAIRING  # as SupervisorLoop.resume does for an interrupted repair
    sup.repair_done(0.1, Report(started=("BE",), restart_set=("BE", "MO")))
    for now in (0.2, 0.7, 1.0, 2.0):
        sup.update({}, now)
    assert EventKind.RECOVERED not in [e.KIND for e in sup.events]  # MO's and BE's outputs never seen
    sup.update({"correct(MotionDelta)": True}, 2.5)
    assert EventKind.RECOVERED not in [e.KIND for e in sup.events]  # BE's DriveCall still unseen
    sup.update({"correct(DriveCall)": True}, 3.0)
    assert EventKind.RECOVERED in [e.KIND for e in sup.events]
