"""The planner against a brute-force reading of docs/contracts.md section 4 on random dependency graphs."""

from __future__ import annotations

from itertools import permutations

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.repair import RepairHistory, plan_repair
from tests.budget import examples

from .helpers import make_model

NAMES = ["A", "B", "C", "D", "E", "F", "G"]


@st.composite
def models_and_diagnoses(draw):
    n = draw(st.integers(min_value=1, max_value=len(NAMES)))
    names = draw(st.permutations(NAMES[:n]))  # file order is not name order
    # a random DAG: an edge may only go from a later name to an earlier one in a random rank
    rank = {name: i for i, name in enumerate(draw(st.permutations(names)))}
    deps = []
    for x in names:
        for y in names:
            if rank[x] > rank[y] and draw(st.integers(0, 3)) == 0:
                deps.append((x, y, draw(st.sampled_from(["strong", "weak"]))))
    diagnoses = draw(
        st.lists(st.lists(st.sampled_from(names), min_size=0, max_size=3, unique=True), min_size=1, max_size=4)
    )
    tried_count = draw(st.integers(0, 4))
    return names, deps, diagnoses, tried_count


def brute_restart_set(deps, diagnosis):
    """Fixpoint: add x whenever (x, y) is strong and y is in the set."""
    members = set(diagnosis)
    changed = True
    while changed:
        changed = False
        for component, on, strength in deps:
            if strength == "strong" and on in members and component not in members:
                members.add(component)
                changed = True
    return frozenset(members)


def brute_candidates(deps, diagnoses):
    sets = {brute_restart_set(deps, d) for d in diagnoses}
    kept = [s for s in sets if not any(s < t for t in sets)]
    return sorted((tuple(sorted(s)) for s in kept), key=lambda s: (-len(s), s))


def brute_order(deps, chosen):
    """The smallest permutation (as a sequence of names) where every dependency inside the set is met."""

    def valid(order):
        pos = {name: i for i, name in enumerate(order)}
        return all(pos[on] < pos[component] for component, on, _ in deps if component in pos and on in pos)

    return min(p for p in permutations(sorted(chosen)) if valid(p))


@settings(max_examples=examples(300), deadline=None)
@given(models_and_diagnoses())
def test_planner_matches_a_brute_force_reading_of_the_rules(case):
    names, deps, diagnoses, tried_count = case
    model = make_model(names, deps)
    expected = brute_candidates(deps, diagnoses)
    history = RepairHistory()
    for candidate in expected[:tried_count]:
        history.record(candidate, 0.0, "failed")
    plan = plan_repair(model, diagnoses, history)
    assert [list(c) for c in plan.candidates] == [list(c) for c in expected]
    untried = expected[tried_count:]
    chosen = untried[0] if untried else tuple(sorted({n for c in expected for n in c}))
    assert plan.chosen == chosen
    assert plan.start_order == brute_order(deps, chosen)
    assert plan.stop_order == tuple(reversed(plan.start_order))


@settings(max_examples=examples(100), deadline=None)
@given(models_and_diagnoses())
def test_every_restart_set_is_closed_under_strong_dependents(case):
    names, deps, diagnoses, _ = case
    plan = plan_repair(make_model(names, deps), diagnoses)
    for candidate in plan.candidates:
        for component, on, strength in deps:
            if strength == "strong" and on in candidate:
                assert component in candidate


@given(models_and_diagnoses())
@settings(max_examples=150, deadline=None)
def test_stop_waves_stop_every_dependent_before_what_it_depends_on_and_nothing_twice(case):
    from mbd.repair.executor import RepairExecutor

    names, deps, diagnoses, _ = case
    plan = plan_repair(make_model(names, deps), diagnoses)
    waves = RepairExecutor._stop_waves(plan, plan.stop_order)
    flat = [name for wave in waves for name in wave]
    assert sorted(flat) == sorted(plan.stop_order) and len(flat) == len(set(flat))
    index = {name: i for i, wave in enumerate(waves) for name in wave}
    for x, y, _strength in deps:  # x depends on y: x stops in an earlier wave than y (brute force over edges)
        if x in index and y in index:
            assert index[x] < index[y]
    if not plan.start_waves:
        assert waves == [[name] for name in plan.stop_order]
