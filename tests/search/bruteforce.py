"""An independent brute-force reading of Definition 8, for the property tests.

It shares nothing with the engine but the Model dataclasses: every rule and
every SAM step (docs/contracts.md section 1) is turned into clauses by truth table
(one blocking clause per falsifying assignment of the formula's atoms, obviously
correct), and each candidate set D is decided by a plain SAT call with AB(D) and
not AB(rest) as unit clauses.  Every subset of the components is tried.
"""

from __future__ import annotations

import itertools
from typing import Callable

from pysat.solvers import Minisat22

from mbd.logic.formula import And, Atom, Const, Formula, Iff, Implies, Not, Or
from mbd.models.model import Model


def evaluate(f: Formula, value: Callable[[str], bool]) -> bool:
    if isinstance(f, Atom):
        return value(f.name)
    if isinstance(f, Const):
        return f.value
    if isinstance(f, Not):
        return not evaluate(f.arg, value)
    if isinstance(f, And):
        return all(evaluate(a, value) for a in f.args)
    if isinstance(f, Or):
        return any(evaluate(a, value) for a in f.args)
    if isinstance(f, Implies):
        return (not evaluate(f.left, value)) or evaluate(f.right, value)
    assert isinstance(f, Iff)
    return evaluate(f.left, value) == evaluate(f.right, value)


def names(f: Formula) -> list[str]:
    if isinstance(f, Atom):
        return [f.name]
    if isinstance(f, Const):
        return []
    if isinstance(f, Not):
        return names(f.arg)
    if isinstance(f, (And, Or)):
        return [n for a in f.args for n in names(a)]
    return names(f.left) + names(f.right)


class BruteForce:
    def __init__(self, model: Model, observations: dict[str, bool]) -> None:
        self.components = list(model.components)
        self.var: dict[str, int] = {}
        self.clauses: list[list[int]] = []
        for formula in self._formulas(model):
            self._add(formula)
        for name, value in observations.items():
            self.clauses.append([self._v(name) if value else -self._v(name)])

    def _v(self, name: str) -> int:
        return self.var.setdefault(name, len(self.var) + 1)

    def _formulas(self, model: Model) -> list[Formula]:
        def ab(x: str) -> Formula:
            return Atom(f"AB({x})")

        out: list[Formula] = []
        sam = [c for c in model.components.values() if c.type is None]
        for c in sam:
            out.append(Implies(Not(ab(c.name)), Atom(f"ok_num_processes({c.name})")))
            for o in c.outputs:
                body: list[Formula] = [Not(ab(c.name))] + [Atom(f"ok({e})") for e in o.inputs]
                out.append(Implies(And(tuple(body)), Atom(f"ok({o.connection})")))
        for e in model.connections:
            out.append(Iff(Atom(f"correct({e})"), Atom(f"ok({e})")))
        for c in sam:
            if c.outputs:
                seen: list[Formula] = [Atom(f"correct({o.connection})") for o in c.outputs]
                if c.processes is not None:
                    seen.append(Atom(f"correct_processes({c.name})"))
                out.append(Implies(And(tuple(seen)), Not(ab(c.name))))
            out.append(Iff(Atom(f"correct_processes({c.name})"), Atom(f"ok_num_processes({c.name})")))
        for rule in model.rules:
            f: Formula = rule.formula  # type: ignore[assignment]
            out.append(Implies(Not(ab(rule.guard)), f) if rule.guard else f)
        return out

    def _add(self, f: Formula) -> None:
        atoms = sorted(set(names(f)))
        for bits in itertools.product((False, True), repeat=len(atoms)):
            assignment = dict(zip(atoms, bits))
            if not evaluate(f, assignment.__getitem__):
                self.clauses.append([-self._v(a) if b else self._v(a) for a, b in assignment.items()] or [])
        if not atoms and not evaluate(f, lambda _n: False):
            self.clauses.append([])

    def _ab(self, component: str) -> int:
        return self._v(f"AB({component})")

    def consistent(self, units: list[int]) -> bool:
        if any(len(c) == 0 for c in self.clauses):
            return False
        with Minisat22(bootstrap_with=self.clauses) as solver:
            return bool(solver.solve(assumptions=units))

    def is_diagnosis(self, faulty: frozenset[str]) -> bool:
        return self.consistent([self._ab(c) if c in faulty else -self._ab(c) for c in self.components])

    def is_conflict(self, normal: frozenset[str]) -> bool:
        return not self.consistent([-self._ab(c) for c in normal])

    def minimal_diagnoses(self, max_card: int | None = None) -> list[list[str]]:
        found: list[frozenset[str]] = []
        limit = len(self.components) if max_card is None else min(max_card, len(self.components))
        for size in range(limit + 1):
            for combo in itertools.combinations(self.components, size):
                candidate = frozenset(combo)
                if any(d <= candidate for d in found):
                    continue
                if self.is_diagnosis(candidate):
                    found.append(candidate)
        return sorted((sorted(d) for d in found), key=lambda d: (len(d), d))

    def minimum_diagnoses(self) -> list[list[str]]:
        minimal = self.minimal_diagnoses()
        if not minimal:
            return []
        smallest = min(len(d) for d in minimal)
        return [d for d in minimal if len(d) == smallest]
