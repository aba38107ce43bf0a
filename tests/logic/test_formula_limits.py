"""Clause conversion of deep and iff-heavy rules: linear growth, equisatisfiable, bounded."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.errors import ModelError, RuleSyntaxError
from mbd.logic.formula import MAX_CLAUSES, And, Atom, Formula, Iff, Implies, Not, Or, to_clauses
from mbd.logic.rules import MAX_FORMULA_DEPTH, parse_rule
from tests.budget import examples

NAMES = ("a", "b", "c", "d")


def evaluate(f: Formula, world: dict[str, bool]) -> bool:
    if isinstance(f, Atom):
        return world[f.name]
    if isinstance(f, Not):
        return not evaluate(f.arg, world)
    if isinstance(f, And):
        return all(evaluate(a, world) for a in f.args)
    if isinstance(f, Or):
        return any(evaluate(a, world) for a in f.args)
    if isinstance(f, Implies):
        return not evaluate(f.left, world) or evaluate(f.right, world)
    assert isinstance(f, Iff)
    return evaluate(f.left, world) == evaluate(f.right, world)


formulas = st.recursive(
    st.sampled_from(NAMES).map(Atom),
    lambda inner: st.one_of(
        inner.map(Not),
        st.tuples(inner, inner).map(lambda p: And(p)),
        st.tuples(inner, inner).map(lambda p: Or(p)),
        st.tuples(inner, inner).map(lambda p: Implies(*p)),
        st.tuples(inner, inner).map(lambda p: Iff(*p)),
    ),
    max_leaves=10,
)


def convert(formula: Formula) -> tuple[list[tuple[int, ...]], dict[str, int], list[int]]:
    atoms: dict[str, int] = {}
    extra: list[int] = []

    def fresh() -> int:
        extra.append(100 + len(extra))
        return extra[-1]

    clauses = to_clauses(formula, lambda name: atoms.setdefault(name, len(atoms) + 1), fresh)
    return clauses, atoms, extra


@settings(max_examples=examples(150), deadline=None)
@given(formulas)
def test_every_assignment_satisfies_the_rule_exactly_when_some_extension_satisfies_its_clauses(
    formula: Formula,
) -> None:
    clauses, atoms, extra = convert(formula)
    names = sorted(atoms)
    for values in itertools.product((False, True), repeat=len(names)):
        world = dict(zip(names, values))
        literal_value = {atoms[n]: world[n] for n in names}
        satisfiable = False
        for aux in itertools.product((False, True), repeat=len(extra)):
            assignment = {**literal_value, **dict(zip(extra, aux))}
            if all(any(assignment[abs(lit)] == (lit > 0) for lit in clause) for clause in clauses):
                satisfiable = True
                break
        assert satisfiable == evaluate(formula, {**{n: False for n in NAMES}, **world})


@pytest.mark.parametrize("atoms", [16, 24, 200])
def test_a_chain_of_iff_converts_to_clauses_linear_in_its_length(atoms: int) -> None:
    clauses, _, extra = convert(parse_rule(" iff ".join(f"a{i}" for i in range(atoms))))
    assert len(clauses) <= 4 * atoms
    assert len(extra) <= atoms


@pytest.mark.slow
def test_a_rule_past_the_clause_limit_is_a_model_error() -> None:
    big = And(tuple(Or((Atom(f"x{i}"), Atom(f"y{i}"))) for i in range(MAX_CLAUSES + 1)))
    with pytest.raises(ModelError, match="more than"):
        convert(big)


def test_a_thousand_nots_parse_by_parity_and_deep_chains_are_refused() -> None:
    assert parse_rule("not " * 1000 + "a") == Atom("a")
    assert parse_rule("not " * 1001 + "a") == Not(Atom("a"))
    with pytest.raises(RuleSyntaxError, match="deep"):
        parse_rule(" implies ".join(["a"] * (MAX_FORMULA_DEPTH + 2)))
    with pytest.raises(RuleSyntaxError, match="parentheses"):
        parse_rule("(" * 1000 + "a" + ")" * 1000)
    with pytest.raises(RuleSyntaxError) as error:
        parse_rule("a and " + "x" * 2_000_000 + " )")
    assert len(str(error.value)) < 400
