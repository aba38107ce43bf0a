"""Formulas of the rule language and their conversion to clauses.

A formula is built from :class:`Atom`, :class:`Const`, :class:`Not`, :class:`And`,
:class:`Or`, :class:`Implies` and :class:`Iff`.  :func:`to_clauses` converts it to
CNF by negation normal form and distribution, which keeps a Horn rule such as
``a and b implies c`` a single Horn clause; where distribution would blow up
(more than :data:`DISTRIBUTION_LIMIT` clauses) the larger disjunct is named by
a fresh atom with a one-directional definition (Plaisted and Greenbaum 1986),
which preserves satisfiability, all that consistency-based diagnosis asks.

``iff`` is the connective that distribution cannot tame: expanded in both
polarities, each side is converted twice, and a chain of n ``iff`` grows as 2^n.
A side of an ``iff`` that holds another ``iff`` is therefore named by a fresh atom
with a two-directional definition (Tseitin 1968), once per distinct subformula,
so the clauses grow linearly with the chain.  A conversion that would still
exceed :data:`MAX_CLAUSES` clauses stops with :class:`~mbd.errors.ModelError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

from mbd.errors import ModelError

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
    "depth_of",
    "DISTRIBUTION_LIMIT",
    "MAX_CLAUSES",
]


@dataclass(frozen=True)
class Atom:
    name: str


@dataclass(frozen=True)
class Const:
    value: bool


@dataclass(frozen=True)
class Not:
    arg: Formula


@dataclass(frozen=True)
class And:
    args: tuple[Formula, ...]


@dataclass(frozen=True)
class Or:
    args: tuple[Formula, ...]


@dataclass(frozen=True)
class Implies:
    left: Formula
    right: Formula


@dataclass(frozen=True)
class Iff:
    left: Formula
    right: Formula


Formula = Atom | Const | Not | And | Or | Implies | Iff

DISTRIBUTION_LIMIT = 64
#: Most clauses one formula may convert to.
MAX_CLAUSES = 100_000


def depth_of(formula: Formula) -> int:
    """How deep operators nest in ``formula`` (an atom is 0), without recursion."""
    deepest = 0
    stack: list[tuple[Formula, int]] = [(formula, 0)]
    while stack:
        f, depth = stack.pop()
        deepest = max(deepest, depth)
        if isinstance(f, Not):
            stack.append((f.arg, depth + 1))
        elif isinstance(f, (And, Or)):
            stack.extend((a, depth + 1) for a in f.args)
        elif isinstance(f, (Implies, Iff)):
            stack.append((f.left, depth + 1))
            stack.append((f.right, depth + 1))
    return deepest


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


class _Conversion:
    """One formula's conversion: the atom interning, the Tseitin names made, the clause count."""

    def __init__(self, atom: Callable[[str], int], fresh: Callable[[], int]) -> None:
        self.atom = atom
        self.fresh = fresh
        self.names: dict[Formula, int] = {}
        self.definitions: _Clauses = []
        self.count = 0

    def check(self, clauses: _Clauses) -> _Clauses:
        if len(clauses) + len(self.definitions) > MAX_CLAUSES:
            raise ModelError(f"the rule converts to more than {MAX_CLAUSES} clauses")
        return clauses

    def literal(self, f: Formula) -> int:
        """A literal equivalent to ``f``: the atom itself, or a Tseitin name defined once."""
        if isinstance(f, Atom):
            return self.atom(f.name)
        if isinstance(f, Not) and isinstance(f.arg, Atom):
            return -self.atom(f.arg.name)
        found = self.names.get(f)
        if found is not None:
            return found
        t = self.fresh()
        self.names[f] = t
        # t -> f and f -> t
        self.definitions += [c | {-t} for c in self.cnf(f, True)]
        self.definitions += [c | {t} for c in self.cnf(f, False)]
        self.check([])
        return t

    def cnf(self, f: Formula, positive: bool) -> _Clauses:
        """CNF of ``f`` (``positive``) or of ``not f``, pushing negations inward."""
        while isinstance(f, Not):
            f, positive = f.arg, not positive
        if isinstance(f, Atom):
            lit = self.atom(f.name)
            return [frozenset((lit if positive else -lit,))]
        if isinstance(f, Const):
            return list(_TRUE) if f.value == positive else list(_FALSE)
        fresh = self.fresh
        if isinstance(f, And):
            if positive:
                return self.check(_conj([self.cnf(a, True) for a in f.args]))
            return self.check(_disj([self.cnf(a, False) for a in f.args], fresh))
        if isinstance(f, Or):
            if positive:
                return self.check(_disj([self.cnf(a, True) for a in f.args], fresh))
            return self.check(_conj([self.cnf(a, False) for a in f.args]))
        if isinstance(f, Implies):
            if positive:
                return self.check(_disj([self.cnf(f.left, False), self.cnf(f.right, True)], fresh))
            return self.check(_conj([self.cnf(f.left, True), self.cnf(f.right, False)]))
        assert isinstance(f, Iff)
        if _holds_iff(f.left) or _holds_iff(f.right):
            left, right = self.literal(f.left), self.literal(f.right)
            if positive:
                return [frozenset((-left, right)), frozenset((left, -right))]
            return [frozenset((left, right)), frozenset((-left, -right))]
        if positive:
            return self.check(
                _conj(
                    [
                        _disj([self.cnf(f.left, False), self.cnf(f.right, True)], fresh),
                        _disj([self.cnf(f.left, True), self.cnf(f.right, False)], fresh),
                    ]
                )
            )
        return self.check(
            _conj(
                [
                    _disj([self.cnf(f.left, True), self.cnf(f.right, True)], fresh),
                    _disj([self.cnf(f.left, False), self.cnf(f.right, False)], fresh),
                ]
            )
        )


def _holds_iff(formula: Formula) -> bool:
    stack = [formula]
    while stack:
        f = stack.pop()
        if isinstance(f, Iff):
            return True
        if isinstance(f, Not):
            stack.append(f.arg)
        elif isinstance(f, (And, Or)):
            stack.extend(f.args)
        elif isinstance(f, Implies):
            stack += [f.left, f.right]
    return False


def to_clauses(
    formula: Formula,
    atom: Callable[[str], int],
    fresh: Callable[[], int],
) -> list[tuple[int, ...]]:
    """CNF clauses (DIMACS literals) equivalent (or equisatisfiable) to ``formula``.

    ``atom`` interns an atom name, ``fresh`` makes an auxiliary atom.  Raises
    :class:`~mbd.errors.ModelError` past :data:`MAX_CLAUSES` clauses.
    """
    conversion = _Conversion(atom, fresh)
    clauses = conversion.cnf(formula, True) + conversion.definitions
    out: list[tuple[int, ...]] = []
    seen: set[frozenset[int]] = set()
    for clause in clauses:
        if any(-lit in clause for lit in clause):
            continue  # tautology
        if clause not in seen:
            seen.add(clause)
            out.append(tuple(sorted(clause, key=lambda lit: (abs(lit), lit))))
    return out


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
