"""Plans, extended problems and extended plans: the seed's Definitions 1, 3, 4 and 5 as checks.

* :func:`simple_execution` is the simple execution semantics of Section 4.2,
  ``[[a]]S = eff(a) ∪ {x ∈ S | ¬x ∉ eff(a)}`` if ``pre(a) ⊆ S``, else **fail**
  (``None`` here), over closed-world states;
* Definition 1: :func:`is_feasible`, ``[[p]]I ≠ fail`` and ``[[p]]I ⊇ G``;
* Definition 3: :class:`ExtendedProblem` ``(I, G, A, inv)`` and its pair
  :class:`ExtendedPlan` ``(p, inv)``;
* Definition 4: :func:`is_feasible_extended`, Definition 1 and the invariant
  consistent with every state the plan passes, ``∀ i: [[a_1..a_i]]I ∪ inv ⊭ ⊥``;
* Definition 5: :func:`successfully_executed`, the belief an execution in the
  environment ends with holds the goal (the executor, :mod:`mbd.robot.planning.executor`,
  gives that belief).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import AbstractSet, Iterable, Mapping, Sequence

from mbd.robot.planning.conditions import Condition, belief_of
from mbd.robot.planning.strips import GroundAction, Literal, Task, literals_hold

__all__ = [
    "simple_execution",
    "states_passed",
    "is_feasible",
    "ExtendedProblem",
    "ExtendedPlan",
    "is_feasible_extended",
    "successfully_executed",
]


def states_passed(plan: Sequence[GroundAction], init: AbstractSet[str]) -> list[frozenset[str]] | None:
    """``[I, [[a_1]]I, ..., [[a_1..a_n]]I]``, or None when an action's precondition fails."""
    states = [frozenset(init)]
    for action in plan:
        if not action.applicable(states[-1]):
            return None
        states.append(action.apply(states[-1]))
    return states


def simple_execution(plan: Sequence[GroundAction], init: AbstractSet[str]) -> frozenset[str] | None:
    """``[[p]]I`` (the true atoms), or None for **fail**."""
    states = states_passed(plan, init)
    return None if states is None else states[-1]


def is_feasible(task: Task, plan: Sequence[GroundAction]) -> bool:
    """Definition 1: the plan executes from ``I`` and ends in a state holding ``G``."""
    final = simple_execution(plan, task.init)
    return final is not None and literals_hold(task.goal, final)


@dataclass(frozen=True)
class ExtendedProblem:
    """Definition 3: a planning problem ``(I, G, A)`` with a plan invariant ``inv``."""

    task: Task
    invariant: Condition


@dataclass(frozen=True)
class ExtendedPlan:
    """The pair ``(p, inv)`` of Definition 3."""

    plan: tuple[GroundAction, ...]
    invariant: Condition

    @property
    def names(self) -> list[str]:
        return [a.name for a in self.plan]


def is_feasible_extended(problem: ExtendedProblem, plan: ExtendedPlan | Sequence[GroundAction]) -> bool:
    """Definition 4: feasible (Definition 1) and ``inv`` consistent with every state passed."""
    actions = plan.plan if isinstance(plan, ExtendedPlan) else tuple(plan)
    states = states_passed(actions, problem.task.init)
    if states is None or not literals_hold(problem.task.goal, states[-1]):
        return False
    return all(problem.invariant.consistent(belief_of(state)) for state in states)


def successfully_executed(goal: Iterable[Literal], belief: Mapping[str, bool]) -> bool:
    """Definition 5 (and 2): the belief the execution ended with holds every goal literal."""
    return all(bool(belief.get(lit.atom, False)) == lit.positive for lit in goal)
