"""The goalkeeper of the seed's Section 5.2 in simulation: plan P2 and the predicate hysteresis.

The ball has stopped slightly inside ``th - h`` of the goalkeeper (Figure 5.3);
its distance is measured with Gaussian noise.  P1 (stay in goal) and P2 (grab the
ball) have precondition = invariant, ``not has_ball and not in_reach(ball)`` and
``not has_ball and in_reach(ball)``.  Without hysteresis ``in_reach(ball)`` flips
with the noise and P2 is aborted and re-chosen again and again; with a hysteresis
as large as the noise needs, P2 is chosen once and kept (the commitment).
"""

from __future__ import annotations

import random
from importlib.resources import files
from typing import Mapping

from mbd.robot.planning.executor import ActionKind, ActionSpec, Agent, Outcome, PlanningProblem
from mbd.robot.planning.grounding import GroundedPredicate, Grounding
from mbd.robot.planning.reader import load_task
from mbd.robot.planning.strips import GroundAction

EXAMPLES = files("mbd.robot.planning") / "examples"
THRESHOLD = 1200.0  # mm, the seed's inReach threshold
NOISE = 100.0  # mm, standard deviation of the ball distance measurement
HYSTERESIS = 200.0  # mm
DISTANCE = THRESHOLD - HYSTERESIS - 20.0  # "slightly less than th - h"
TICKS = 600  # 60 s at 10 Hz


class Keeper:
    """Actuator (records the plans' actions) and observation source (noisy distance)."""

    def __init__(self, hysteresis: float, seed: int) -> None:
        self.rng = random.Random(seed)
        self.grounding = Grounding([GroundedPredicate("in_reach(ball)", THRESHOLD, hysteresis)])
        self.started: list[str] = []

    def start(self, action: GroundAction, now: float) -> None:
        self.started.append(action.name)

    def step(self, action: GroundAction, now: float) -> bool:
        return True

    def halt(self, now: float) -> None:
        pass

    def observe(self, now: float) -> Mapping[str, bool]:
        measured = self.rng.gauss(DISTANCE, NOISE)
        obs = self.grounding.ground({"in_reach(ball)": measured})
        obs["has_ball"] = False  # the ball lies still: the grab never completes in this window
        return obs


def _run(hysteresis: float, seed: int) -> tuple[Agent, Keeper]:
    task = load_task(str(EXAMPLES / "goalkeeper-domain.pddl"), str(EXAMPLES / "goalkeeper-problem.pddl"))
    p1 = "not has_ball and not in_reach(ball)"
    p2 = "not has_ball and in_reach(ball)"
    kb = [
        PlanningProblem("P2", goal="has_ball", precondition=p2, invariant=p2),
        PlanningProblem("P1", goal="guarding", precondition=p1, invariant=p1),
    ]
    keeper = Keeper(hysteresis, seed)
    ticks = iter(range(TICKS + 1))
    agent = Agent(
        task,
        kb,
        {"grab": ActionSpec(ActionKind.DURATIVE), "stay_in_goal": ActionSpec(ActionKind.DURATIVE)},
        keeper,
        keeper,
        clock=lambda: next(ticks) / 10.0,
    )
    for _ in range(TICKS):
        agent.tick()
    return agent, keeper


def _p2_chosen(agent: Agent) -> int:
    return sum(1 for r in agent.history if r.problem == "P2" and r.ended is None)


def test_without_hysteresis_p2_is_aborted_and_rechosen_several_times() -> None:
    for seed in (1, 2, 3):
        agent, keeper = _run(0.0, seed)
        chosen = _p2_chosen(agent)
        aborted = sum(1 for r in agent.records() if r.problem == "P2" and r.outcome is Outcome.ABORTED)
        assert chosen >= 3, (seed, chosen)
        assert aborted >= chosen - 1
        assert keeper.started.count("grab(ball)") == chosen


def test_with_a_large_enough_hysteresis_p2_is_chosen_once_and_kept() -> None:
    for seed in (1, 2, 3):
        agent, keeper = _run(HYSTERESIS, seed)
        assert _p2_chosen(agent) == 1, seed
        assert not any(r.problem == "P2" for r in agent.records())  # never ended: committed
        assert keeper.started.count("grab(ball)") == 1


def test_every_grounded_predicate_starts_false_and_is_false_while_unmeasured() -> None:
    predicate = GroundedPredicate("in_reach(ball)", THRESHOLD, HYSTERESIS)
    assert predicate.value is False
    assert predicate.update(THRESHOLD - HYSTERESIS - 1) is True
    assert predicate.update(THRESHOLD + HYSTERESIS - 1) is True  # inside the band: kept
    assert predicate.update(None) is False
    assert predicate.update(THRESHOLD - 1) is False  # must come below th - h again
    relative = GroundedPredicate("in_reach(ball)", 1000.0, relative=0.1)
    assert relative.update(905.0) is False and relative.update(899.0) is True and relative.update(1099.0) is True
