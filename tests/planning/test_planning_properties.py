"""The planner's reasoning against brute force: plan search, kernels, and rule-language conditions."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.logic.formula import And, Atom, Formula, Iff, Implies, Not, Or
from mbd.robot.planning.conditions import Condition
from mbd.robot.planning.kernels import compute_kernels
from mbd.robot.planning.plans import simple_execution
from mbd.robot.planning.search import plan_or_none
from mbd.robot.planning.strips import GroundAction, Literal, Task, literals_hold
from tests.budget import examples

ATOMS = ("p", "q", "r", "s")


def literal() -> st.SearchStrategy[Literal]:
    return st.builds(Literal, st.sampled_from(ATOMS), st.booleans())


def action(name: str) -> st.SearchStrategy[GroundAction]:
    return st.builds(
        lambda pre, eff: GroundAction(name, (), tuple(dict.fromkeys(pre)), tuple(dict.fromkeys(eff))),
        st.lists(literal(), max_size=2),
        st.lists(literal(), min_size=1, max_size=2),
    )


tasks = st.builds(
    lambda acts, init, goal: Task(
        "t", "d", {}, {a: 0 for a in ATOMS}, frozenset(init), tuple(dict.fromkeys(goal)), tuple(acts)
    ),
    st.tuples(*(action(f"a{i}") for i in range(4))),
    st.sets(st.sampled_from(ATOMS)),
    st.lists(literal(), min_size=1, max_size=3),
)


def shortest_by_enumeration(task: Task, limit: int = 5) -> int | None:
    for length in range(limit + 1):
        for seq in itertools.product(task.actions, repeat=length):
            final = simple_execution(seq, task.init)
            if final is not None and literals_hold(task.goal, final):
                return length
    return None


@settings(max_examples=examples(60), deadline=None)
@given(tasks)
def test_the_search_finds_a_shortest_feasible_plan_or_proves_there_is_none(task: Task) -> None:
    plan = plan_or_none(task)
    expected = shortest_by_enumeration(task)
    if plan is None:
        # 16 states: a plan, if any, is at most 15 actions long; enumeration to 5 must agree
        # whenever it finds one
        assert expected is None
        return
    final = simple_execution(plan, task.init)
    assert final is not None and literals_hold(task.goal, final)  # Definition 1
    if expected is not None:
        assert len(plan) == expected


@settings(max_examples=examples(60), deadline=None)
@given(tasks)
def test_every_kernel_holds_in_the_state_before_its_action(task: Task) -> None:
    plan = plan_or_none(task)
    if plan is None:
        return
    kernels = compute_kernels(task.goal, plan)
    state = task.init
    for kernel, step in zip(kernels, plan):
        assert literals_hold(kernel, state)
        # and the kernel is enough: from any state holding it, the rest of the plan reaches the goal
        state = step.apply(state)
    assert literals_hold(kernels[-1], state)
    for i, kernel in enumerate(kernels):
        forced = frozenset(lit.atom for lit in kernel if lit.positive)
        final = simple_execution(plan[i:], forced)
        assert final is not None and literals_hold(task.goal, final)


def formulas() -> st.SearchStrategy[Formula]:
    leaves = st.sampled_from([Atom(a) for a in ATOMS])
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            st.builds(Not, inner),
            st.builds(lambda a, b: And((a, b)), inner, inner),
            st.builds(lambda a, b: Or((a, b)), inner, inner),
            st.builds(Implies, inner, inner),
            st.builds(Iff, inner, inner),
        ),
        max_leaves=6,
    )


def text(f: Formula) -> str:
    if isinstance(f, Atom):
        return f.name
    if isinstance(f, Not):
        return f"not ({text(f.arg)})"
    if isinstance(f, And):
        return "(" + " and ".join(text(a) for a in f.args) + ")"
    if isinstance(f, Or):
        return "(" + " or ".join(text(a) for a in f.args) + ")"
    if isinstance(f, Implies):
        return f"({text(f.left)} implies {text(f.right)})"
    assert isinstance(f, Iff)
    return f"({text(f.left)} iff {text(f.right)})"


def evaluate(f: Formula, values: dict[str, bool]) -> bool:
    if isinstance(f, Atom):
        return values.get(f.name, False)
    if isinstance(f, Not):
        return not evaluate(f.arg, values)
    if isinstance(f, And):
        return all(evaluate(a, values) for a in f.args)
    if isinstance(f, Or):
        return any(evaluate(a, values) for a in f.args)
    if isinstance(f, Implies):
        return not evaluate(f.left, values) or evaluate(f.right, values)
    assert isinstance(f, Iff)
    return evaluate(f.left, values) == evaluate(f.right, values)


@settings(max_examples=examples(60), deadline=None)
@given(formulas(), st.dictionaries(st.sampled_from(ATOMS), st.booleans()))
def test_conditions_agree_with_the_truth_table_under_the_closed_world(
    formula: Formula, belief: dict[str, bool]
) -> None:
    condition = Condition(text(formula))
    truth = evaluate(formula, belief)
    try:
        assert condition.consistent(belief) == truth
        assert condition.entailed(belief) == truth
    finally:
        condition.close()
