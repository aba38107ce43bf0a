"""The rule language: precedence, grouping, canonical atoms, errors with line and column."""

from __future__ import annotations

import pytest

from mbd.errors import RuleSyntaxError
from mbd.logic.formula import And, Atom, Iff, Implies, Not, Or, to_clauses
from mbd.logic.rules import canonical_atom, parse_rule


def test_precedence_from_not_to_iff() -> None:
    f = parse_rule("not a and b or c implies d iff e")
    assert f == Iff(Implies(Or((And((Not(Atom("a")), Atom("b"))), Atom("c"))), Atom("d")), Atom("e"))


def test_implies_groups_to_the_right() -> None:
    assert parse_rule("a implies b implies c") == Implies(Atom("a"), Implies(Atom("b"), Atom("c")))


def test_atoms_with_arguments_are_canonical() -> None:
    assert parse_rule("correct( Motion_Delta )") == Atom("correct(Motion_Delta)")
    assert canonical_atom("f(a , b)") == "f(a,b)"
    assert parse_rule("10") == Atom("10")


def test_horn_rule_stays_one_horn_clause() -> None:
    atoms: dict[str, int] = {}
    clauses = to_clauses(parse_rule("a and b implies c"), lambda n: atoms.setdefault(n, len(atoms) + 1), lambda: 99)
    assert clauses == [(-1, -2, 3)]


@pytest.mark.parametrize(
    "text, column",
    [("a and", 6), ("a and (b or c", 14), ("f(a,", 5), ("a b", 3), ("a # b", 3), ("and a", 1)],
)
def test_syntax_errors_name_line_and_column(text: str, column: int) -> None:
    with pytest.raises(RuleSyntaxError) as info:
        parse_rule(text, "m.xml", 7)
    assert info.value.line == 7
    assert info.value.column == column
    assert str(info.value).startswith(f"m.xml:7:{column}: ")
