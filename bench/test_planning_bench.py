"""Planner benchmarks: planning time for the delivery and soccer domains (target: under 10 ms per plan).

Each group compares the planner with a plain baseline measured in the same run
(``pytest bench/test_planning_bench.py --benchmark-group-by=group``):

- ``plan-delivery`` / ``plan-msl``: :func:`mbd.robot.planning.search.find_plan`
  (breadth-first over bit-set states) against the same breadth-first search over
  sets of atom names, on the seed's delivery robot and on the soccer robot
  (from nothing known to the ball kicked: search, approach, line up, kick).
- ``read-msl``: reading and grounding the soccer domain and problem with the
  ``pddl`` parser (what PL does once at start).
- ``replan-on-finding``: one tick of the soccer robot's Π loop in which a finding
  of a blocked robot breaks the running plan's invariant and the next plan is
  chosen and planned, against a tick that only executes (no finding).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import pytest

from mbd.robot.planning.executor import Agent
from mbd.robot.planning.msl import SPECS, MslGrounding, knowledge_base, msl_task
from mbd.robot.planning.reader import load_task
from mbd.robot.planning.search import find_plan
from mbd.robot.planning.strips import GroundAction, Task
from mbd.robot.services.pl import BehaviourActuator

EXAMPLES = Path(__file__).resolve().parents[1] / "robot" / "planning" / "examples"


def naive_plan(task: Task) -> list[GroundAction]:
    """Baseline: breadth-first search over frozensets of atom names."""
    start = frozenset(task.init)
    parent: dict[frozenset[str], tuple[frozenset[str], GroundAction] | None] = {start: None}
    frontier = deque([start])
    while frontier:
        state = frontier.popleft()
        if all(lit.holds(state) for lit in task.goal):
            plan = []
            while (step := parent[state]) is not None:
                state, action = step
                plan.append(action)
            return plan[::-1]
        for action in task.actions:
            if action.applicable(state):
                nxt = action.apply(state)
                if nxt not in parent:
                    parent[nxt] = (state, action)
                    frontier.append(nxt)
    raise AssertionError("no plan")


DELIVERY = load_task(EXAMPLES / "delivery-domain.pddl", EXAMPLES / "delivery-problem.pddl")
MSL = msl_task()


@pytest.mark.benchmark(group="plan-delivery")
def test_plan_delivery(benchmark) -> None:  # type: ignore[no-untyped-def]
    plan = benchmark(find_plan, DELIVERY)
    assert len(plan) == 4


@pytest.mark.benchmark(group="plan-delivery")
def test_plan_delivery_baseline_sets(benchmark) -> None:  # type: ignore[no-untyped-def]
    assert len(benchmark(naive_plan, DELIVERY)) == 4


@pytest.mark.benchmark(group="plan-msl")
def test_plan_msl(benchmark) -> None:  # type: ignore[no-untyped-def]
    plan = benchmark(find_plan, MSL)
    assert [a.schema for a in plan] == ["search", "approach", "line_up", "kick"]


@pytest.mark.benchmark(group="plan-msl")
def test_plan_msl_baseline_sets(benchmark) -> None:  # type: ignore[no-untyped-def]
    assert len(benchmark(naive_plan, MSL)) == 4


@pytest.mark.benchmark(group="read-msl")
def test_read_and_ground_msl(benchmark) -> None:  # type: ignore[no-untyped-def]
    task = benchmark(load_task, EXAMPLES / "msl-domain.pddl", EXAMPLES / "msl-problem.pddl")
    assert len(task.actions) == len(MSL.actions)


class _Clock:
    now = 0.0

    def __call__(self) -> float:
        return self.now


def _agent_getting_the_ball() -> tuple[Agent, MslGrounding, _Clock]:
    clock = _Clock()
    grounding = MslGrounding()
    agent = Agent(MSL, knowledge_base(), SPECS, BehaviourActuator(), grounding, clock)
    grounding.note_state({"pose": [-2.0, 0.0, 0.0], "ball": [0.0, 2.5]}, 0.0)
    agent.tick()
    assert agent.current_problem is not None and agent.current_problem.name == "get"
    return agent, grounding, clock


@pytest.mark.benchmark(group="replan-on-finding")
def test_finding_breaks_the_invariant_and_the_next_plan_is_chosen(benchmark) -> None:  # type: ignore[no-untyped-def]
    def setup():  # type: ignore[no-untyped-def]
        agent, grounding, clock = _agent_getting_the_ball()
        clock.now = 0.1
        grounding.note_finding([["env"]], clock.now)
        return (agent, clock), {}

    def abort_and_replan(agent: Agent, clock: _Clock) -> None:
        agent.tick()  # the invariant fails: aborted
        clock.now = 0.2
        agent.tick()  # the next problem is chosen and planned

    benchmark.pedantic(abort_and_replan, setup=setup, rounds=200)


@pytest.mark.benchmark(group="replan-on-finding")
def test_two_ticks_executing_baseline(benchmark) -> None:  # type: ignore[no-untyped-def]
    def setup():  # type: ignore[no-untyped-def]
        agent, grounding, clock = _agent_getting_the_ball()
        return (agent, clock), {}

    def two_ticks(agent: Agent, clock: _Clock) -> None:
        clock.now = 0.1
        agent.tick()
        clock.now = 0.2
        agent.tick()

    benchmark.pedantic(two_ticks, setup=setup, rounds=200)
