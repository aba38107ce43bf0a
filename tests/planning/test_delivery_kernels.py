"""The delivery robot of the seed's Sections 4.1-4.4: its plan, Definitions 1 and 4, Table 4.1."""

from __future__ import annotations

from mbd.robot.planning.conditions import Condition
from mbd.robot.planning.kernels import compute_kernels
from mbd.robot.planning.plans import (
    ExtendedPlan,
    ExtendedProblem,
    is_feasible,
    is_feasible_extended,
    simple_execution,
)
from mbd.robot.planning.search import find_plan
from mbd.robot.planning.strips import Literal

from .delivery_world import INVARIANT, delivery_task

# Table 4.1 as the seed prints it (Room_D -> room_d, L/letter -> letter), with the
# quantifier "for all x: object(x), not hold(x)" expanded over the objects (the letter).
FORALL_NOT_HOLD = ["not hold(letter)"]
TABLE_4_1 = [
    [
        "accessible(room_d)",
        "not at(room_d)",
        "not at(room_a)",
        "isat(letter,room_a)",
        *FORALL_NOT_HOLD,
        "accessible(room_a)",
        "at(room_c)",
    ],
    ["accessible(room_d)", "not at(room_d)", "at(room_a)", "isat(letter,room_a)", *FORALL_NOT_HOLD],
    ["hold(letter)", "accessible(room_d)", "not at(room_d)", "at(room_a)"],
    ["at(room_d)", "hold(letter)"],
    ["isat(letter,room_d)"],
]


def test_the_planner_finds_the_seeds_plan_move_pickup_move_release() -> None:
    task = delivery_task()
    plan = find_plan(task)
    assert [a.name for a in plan] == [
        "move(room_c, room_a)",
        "pickup(room_a, letter)",
        "move(room_a, room_d)",
        "release(room_d, letter)",
    ]
    assert is_feasible(task, plan)  # Definition 1


def test_kernels_k1_to_k5_are_table_4_1_literal_for_literal() -> None:
    task = delivery_task()
    kernels = compute_kernels(task.goal, find_plan(task))
    assert len(kernels) == 5
    for number, (computed, printed) in enumerate(zip(kernels, TABLE_4_1), 1):
        as_text = [str(lit) for lit in computed]
        assert len(as_text) == len(set(as_text)), f"K{number} repeats a literal"
        assert sorted(as_text) == sorted(printed), f"K{number}"


def test_each_kernel_holds_in_the_state_before_its_action() -> None:
    task = delivery_task()
    plan = find_plan(task)
    state = task.init
    kernels = compute_kernels(task.goal, plan)
    for kernel, action in zip(kernels, plan):
        assert all(lit.holds(state) for lit in kernel)
        state = action.apply(state)
    assert all(lit.holds(state) for lit in kernels[-1])


def test_the_invariant_makes_a_feasible_extended_plan_definition_4() -> None:
    task = delivery_task()
    plan = find_plan(task)
    problem = ExtendedProblem(task, Condition(INVARIANT))
    assert is_feasible_extended(problem, ExtendedPlan(tuple(plan), problem.invariant))
    closed = ExtendedProblem(task.with_goal(task.goal, task.init - {"accessible(room_d)"}), problem.invariant)
    assert not is_feasible_extended(closed, plan)  # room D closed: no longer feasible


def test_a_plan_whose_precondition_fails_is_not_feasible_definition_1() -> None:
    task = delivery_task()
    plan = find_plan(task)
    assert simple_execution(plan[1:], task.init) is None  # pickup while in room C: fail
    assert not is_feasible(task, plan[:3])  # the letter is never released


def test_a_goal_of_literals_and_negations() -> None:
    task = delivery_task()
    plan = find_plan(task, goal=[Literal("hold(letter)"), Literal("at(room_a)", False)])
    final = simple_execution(plan, task.init)
    assert final is not None and "hold(letter)" in final and "at(room_a)" not in final
