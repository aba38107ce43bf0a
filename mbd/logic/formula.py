"""Formulas of the rule language and their conversion to clauses.

A formula is built from :class:`Atom`, :class:`Const`, :class:`Not`, :class:`And`,
:class:`Or`, :class:`Implies` and :class:`Iff`.  :func:`to_clauses` converts it to
CNF by negation normal form and distribution, which keeps a Horn rule such as
``a and b implies c`` a single Horn clause; where distribution would blow up
(more than :data:`DISTRIBUTION_LIMIT` clauses) the larger disjunct is named by
a fresh atom with a one-directional definition (Plaisted and Greenbaum 1986),
which preserves satisfiability, all that consistency-based diagnosis asks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, Union

__all__ = [
    "Formula",
    "Atom",
    "Const",
    "Not",
    "And",
    "Or",
    "Implies",
    "Iff",
    "atoms_of",
    "substitute",
    "to_clauses",
    "DISTRIBUTION_LIMIT",
]


@dataclass(frozen=True)
class Atom:
    name: str


@dataclass(frozen=True)
class Const:
    value: bool


@dataclass(frozen=True)
class Not:
    arg: "Formula"


@dataclass(frozen=True)
class And:
    args: tuple["Formula", ...]


@dataclass(frozen=True)
class Or:
    args: tuple["Formula", ...]


@dataclass(frozen=True)
class Implies:
    left: "Formula"
    right: "Formula"


@dataclass(frozen=True)
class Iff:
    left: "Formula"
    right: "Formula"


Formula = Union[Atom, Const, Not, And, Or, Implies, Iff]

DISTRIBUTION_LIMIT = 64


def atoms_of(formula: Formula) -> Iterator[str]:
    """Every atom name in the formula (with repetitions), left to right."""
    if isinstance(formula, Atom):
        yield formula.name
    elif isinstance(formula, Not):
        yield from atoms_of(formula.arg)
    elif isinstance(formula, (And, Or)):
        for arg in formula.args:
            yield from atoms_of(arg)
    elif isinstance(formula, (Implies, Iff)):
        yield from atoms_of(formula.left)
        yield from atoms_of(formula.right)


def substitute(formula: Formula, rename: Callable[[str], str]) -> Formula:
    """The formula with every atom name passed through ``rename``."""
    if isinstance(formula, Atom):
        return Atom(rename(formula.name))
    if isinstance(formula, Const):
        return formula
    if isinstance(formula, Not):
        return Not(substitute(formula.arg, rename))
    if isinstance(formula, And):
        return And(tuple(substitute(a, rename) for a in formula.args))
    if isinstance(formula, Or):
        return Or(tuple(substitute(a, rename) for a in formula.args))
    if isinstance(formula, Implies):
        return Implies(substitute(formula.left, rename), substitute(formula.right, rename))
    return Iff(substitute(formula.left, rename), substitute(formula.right, rename))


# A clause set in construction: list of frozensets of literals; literals are ints.
_Clauses = list[frozenset[int]]
_TRUE: _Clauses = []
_FALSE: _Clauses = [frozenset()]


def to_clauses(
    formula: Formula,
    atom: Callable[[str], int],
    fresh: Callable[[], int],
) -> list[tuple[int, ...]]:
    """CNF clauses (DIMACS literals) equivalent (or equisatisfiable) to ``formula``.

    ``atom`` interns an atom name, ``fresh`` makes an auxiliary atom.
    """
    clauses = _cnf(formula, True, atom, fresh)
    out: list[tuple[int, ...]] = []
    seen: set[frozenset[int]] = set()
    for clause in clauses:
        if any(-lit in clause for lit in clause):
            continue  # tautology
        if clause not in seen:
            seen.add(clause)
            out.append(tuple(sorted(clause, key=lambda lit: (abs(lit), lit))))
    return out


def _cnf(f: Formula, positive: bool, atom: Callable[[str], int], fresh: Callable[[], int]) -> _Clauses:
    """CNF of ``f`` (``positive``) or of ``not f``, pushing negations inward."""
    if isinstance(f, Atom):
        lit = atom(f.name)
        return [frozenset((lit if positive else -lit,))]
    if isinstance(f, Const):
        return list(_TRUE) if f.value == positive else list(_FALSE)
    if isinstance(f, Not):
        return _cnf(f.arg, not positive, atom, fresh)
    if isinstance(f, And):
        if positive:
            return _conj([_cnf(a, True, atom, fresh) for a in f.args])
        return _disj([_cnf(a, False, atom, fresh) for a in f.args], fresh)
    if isinstance(f, Or):
        if positive:
            return _disj([_cnf(a, True, atom, fresh) for a in f.args], fresh)
        return _conj([_cnf(a, False, atom, fresh) for a in f.args])
    if isinstance(f, Implies):
        if positive:
            return _disj([_cnf(f.left, False, atom, fresh), _cnf(f.right, True, atom, fresh)], fresh)
        return _conj([_cnf(f.left, True, atom, fresh), _cnf(f.right, False, atom, fresh)])
    # Iff
    if positive:
        return _conj([
            _disj([_cnf(f.left, False, atom, fresh), _cnf(f.right, True, atom, fresh)], fresh),
            _disj([_cnf(f.left, True, atom, fresh), _cnf(f.right, False, atom, fresh)], fresh),
        ])
    return _conj([
        _disj([_cnf(f.left, True, atom, fresh), _cnf(f.right, True, atom, fresh)], fresh),
        _disj([_cnf(f.left, False, atom, fresh), _cnf(f.right, False, atom, fresh)], fresh),
    ])


def _conj(parts: list[_Clauses]) -> _Clauses:
    out: _Clauses = []
    for part in parts:
        out.extend(part)
    return out


def _disj(parts: list[_Clauses], fresh: Callable[[], int]) -> _Clauses:
    """CNF of a disjunction of CNFs, by distribution with a size limit."""
    result: _Clauses = [frozenset()]  # the empty disjunction is false
    for part in parts:
        if not part:  # a true disjunct makes the whole disjunction true
            return []
        if len(result) * len(part) > DISTRIBUTION_LIMIT:
            # name the larger side: t -> side (each clause with not t), keep t in place
            big, small = (result, part) if len(result) >= len(part) else (part, result)
            t = fresh()
            defined = [c | {-t} for c in big]
            result = [c | {t} for c in small] + defined
            continue
        result = [a | b for a in result for b in part]
    return result
