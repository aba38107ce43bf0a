"""Conditions in the rule language, decided by mbd's SAT prover.

Plan invariants and the preconditions ``C_i`` of a knowledge base Π (seed
eqs. 4.7 and 4.8) are sentences of the rule language the model files use
(``not``, ``and``, ``or``, ``implies``, ``iff``; :mod:`mbd.logic.rules`), over the
same ground atoms as the planner's (``accessible(room_d)``).  A condition is
compiled once into an :class:`mbd.logic.theory.Theory` and checked with
:class:`mbd.provers.sat.SatProver` against a belief, a set of ground literals:

* :meth:`Condition.consistent` is ``inv ∪ S ⊭ ⊥`` (eq. 4.7);
* :meth:`Condition.entailed` is ``S ⊨ C`` (the ``select`` of Π), decided as the
  inconsistency of ``S ∪ {¬C}``.

Beliefs are closed-world (seed Section 4.2: "any predicate remains false until
it is observed as true"): an atom of the condition that the belief does not
name is taken as false.
"""

from __future__ import annotations

from fractions import Fraction
from typing import AbstractSet, Mapping

from mbd.logic.formula import Formula, Not, atoms_of, to_clauses
from mbd.logic.rules import parse_rule
from mbd.logic.theory import Theory
from mbd.provers.sat import SatProver

__all__ = ["Condition", "Belief", "belief_of"]

#: A belief: atom -> truth value; atoms it does not name are false (closed world).
Belief = Mapping[str, bool]


def belief_of(true_atoms: AbstractSet[str]) -> dict[str, bool]:
    """The closed-world belief whose true atoms are ``true_atoms``."""
    return {atom: True for atom in true_atoms}


class _Check:
    """One formula's clauses in a SAT prover; ``satisfiable(belief)``."""

    def __init__(self, formula: Formula, name: str) -> None:
        self.theory = Theory(name=name)
        self.atoms = tuple(dict.fromkeys(atoms_of(formula)))
        for atom in self.atoms:
            self.theory.atom(atom)
        self.theory.add_clauses(to_clauses(formula, self.theory.atom, self.theory.fresh))
        self.prover = SatProver(self.theory)

    def satisfiable(self, belief: Belief) -> bool:
        observations: dict[str, bool | Fraction] = {atom: bool(belief.get(atom, False)) for atom in self.atoms}
        self.prover.reset(observations)
        return self.prover.consistent_with_faults(frozenset())

    def close(self) -> None:
        self.prover.close()


class Condition:
    """A rule-language sentence checked against beliefs (consistency and entailment)."""

    def __init__(self, text: str, source: str | None = None, line: int | None = None) -> None:
        self.text = " ".join(text.split())
        self.formula = parse_rule(text, source, line)
        self._consistency = _Check(self.formula, "condition")
        self._refutation = _Check(Not(self.formula), "refutation")

    @property
    def atoms(self) -> tuple[str, ...]:
        return self._consistency.atoms

    def consistent(self, belief: Belief) -> bool:
        """``self ∪ S ⊭ ⊥`` for the closed-world belief ``S``."""
        return self._consistency.satisfiable(belief)

    def entailed(self, belief: Belief) -> bool:
        """``S ⊨ self``: ``S ∪ {¬self}`` is inconsistent."""
        return not self._refutation.satisfiable(belief)

    def close(self) -> None:
        self._consistency.close()
        self._refutation.close()

    def __str__(self) -> str:
        return self.text

    def __repr__(self) -> str:
        return f"Condition({self.text!r})"
