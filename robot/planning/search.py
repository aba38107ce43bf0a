"""Plan search: breadth-first over ground STRIPS states, shortest plans first.

Our own search rather than a library's, for three reasons: the domains the robot
plans in (the seed's delivery robot, the soccer robot's handful of actions) have
tens of ground actions and a few hundred reachable states, where a breadth-first
search over bit-set states answers in well under a millisecond (bench/); it is
exact (a shortest plan, or the proof that none exists, which the planner service
needs to fall back to another problem of its knowledge base); and it is
deterministic (actions in name order, so the same problem always gives the same
plan, the seed's ``move-pickup-move-release``).  Library planners (pyperplan,
unified-planning's engines) bring their own PDDL readers and start-up costs that
exceed the whole search here.

States are integers with one bit per ground atom; an action is four masks
(positive and negative precondition, add and delete), so applying one is two
bit operations (Fikes and Nilsson 1971's STRIPS semantics, the seed's
Section 4.2: ``eff(a) ∪ {x ∈ S | ¬x ∉ eff(a)}``).  Atoms that occur in no action
and no goal cannot change and are kept out of the bit set.
"""

from __future__ import annotations

from collections import deque
from typing import AbstractSet, Iterable

from mbd.robot.planning.errors import NoPlanError
from mbd.robot.planning.strips import GroundAction, Literal, Task

__all__ = ["find_plan", "plan_or_none", "MAX_STATES"]

#: The search gives up (no plan) after expanding this many states.
MAX_STATES = 1_000_000


def _masks(literals: Iterable[Literal], bit: dict[str, int]) -> tuple[int, int]:
    pos = neg = 0
    for lit in literals:
        if lit.positive:
            pos |= bit[lit.atom]
        else:
            neg |= bit[lit.atom]
    return pos, neg


def plan_or_none(
    task: Task, init: AbstractSet[str] | None = None, goal: Iterable[Literal] | None = None
) -> list[GroundAction] | None:
    """A shortest plan from ``init`` (the task's by default) to ``goal``, or None."""
    start_atoms = task.init if init is None else frozenset(init)
    goal_literals = tuple(task.goal if goal is None else goal)
    bit: dict[str, int] = {}
    for action in task.actions:
        for lit in action.pre + action.eff:
            bit.setdefault(lit.atom, 1 << len(bit))
    for lit in goal_literals:
        if lit.atom not in bit:
            # an atom no action touches: the goal literal holds now or never
            if lit.holds(start_atoms):
                continue
            return None
    goal_pos, goal_neg = _masks((g for g in goal_literals if g.atom in bit), bit)
    start = 0
    for atom in start_atoms:
        if atom in bit:
            start |= bit[atom]
    compiled = []
    for action in task.actions:
        pre_pos, pre_neg = _masks(action.pre, bit)
        add, delete = _masks(action.eff, bit)
        compiled.append((pre_pos, pre_neg, add, ~delete, action))
    if start & goal_pos == goal_pos and not start & goal_neg:
        return []
    parent: dict[int, tuple[int, GroundAction] | None] = {start: None}
    frontier = deque([start])
    while frontier and len(parent) < MAX_STATES:
        state = frontier.popleft()
        for pre_pos, pre_neg, add, keep, action in compiled:
            if state & pre_pos != pre_pos or state & pre_neg:
                continue
            successor = (state & keep) | add
            if successor in parent:
                continue
            parent[successor] = (state, action)
            if successor & goal_pos == goal_pos and not successor & goal_neg:
                plan: list[GroundAction] = []
                current = successor
                while (step := parent[current]) is not None:
                    current, taken = step
                    plan.append(taken)
                plan.reverse()
                return plan
            frontier.append(successor)
    return None


def find_plan(
    task: Task, init: AbstractSet[str] | None = None, goal: Iterable[Literal] | None = None
) -> list[GroundAction]:
    """As :func:`plan_or_none`, raising :class:`NoPlanError` (naming the problem file) when there is no plan."""
    plan = plan_or_none(task, init, goal)
    if plan is None:
        raise NoPlanError(f"no plan reaches the goal of {task.name}", task.source)
    return plan
