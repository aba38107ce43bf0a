"""Choosing the prover for a theory, and combining the Boolean and value parts.

Horn theories go to LTUR (:mod:`mbd.provers.ltur`), the rest to SAT
(:mod:`mbd.provers.sat`).  The incremental LTUR beats a python-sat call on Horn
theories of every size measured (``bench/test_prover_bench.py``; figures in the
README), so the choice depends on the theory's form only.  Value components
add the value-propagation prover; the two parts share no atoms, so the union is
consistent exactly when both parts are.
"""

from __future__ import annotations

from mbd.errors import UsageError
from mbd.logic.theory import Theory
from mbd.models.observations import Observations
from mbd.provers.ltur import LturProver
from mbd.provers.prover import Prover
from mbd.provers.sat import SatProver
from mbd.provers.values import ValueProver

__all__ = ["make_prover", "CompositeProver", "PROVERS"]

PROVERS = ("auto", "ltur", "sat")


class CompositeProver:
    """A Boolean prover and a value prover over disjoint parts of one theory."""

    def __init__(self, theory: Theory, parts: list[Prover]) -> None:
        self.theory = theory
        self.parts = parts
        self.name = "+".join(p.name for p in parts)

    @property
    def checks(self) -> int:
        return sum(getattr(p, "checks", 0) for p in self.parts)

    def reset(self, observations: Observations) -> None:
        for part in self.parts:
            part.reset(observations)

    def conflict(self, excluded: frozenset[int]) -> frozenset[int] | None:
        for part in self.parts:
            found = part.conflict(excluded)
            if found is not None:
                return found
        return None

    def consistent_with_faults(self, excluded: frozenset[int]) -> bool:
        return all(part.consistent_with_faults(excluded) for part in self.parts)

    def conflict_of(self, normals: frozenset[int]) -> frozenset[int] | None:
        for part in self.parts:
            found = part.conflict_of(normals)
            if found is not None:
                return found
        return None


def make_prover(theory: Theory, prover: str = "auto") -> Prover:
    """The prover for ``theory``: ``auto`` (LTUR if Horn, else SAT), ``ltur`` or ``sat``."""
    if prover not in PROVERS:
        raise UsageError(f"unknown prover {prover!r} (choose from {', '.join(PROVERS)})")
    parts: list[Prover] = []
    if theory.clauses or not theory.values:
        horn = theory.is_horn()
        if prover == "ltur" and not horn:
            raise UsageError("the LTUR prover needs a Horn theory; this model is not Horn")
        if prover == "sat" or (prover == "auto" and not horn):
            parts.append(SatProver(theory))
        else:
            parts.append(LturProver(theory))
    if theory.values:
        parts.append(ValueProver(theory))
    if len(parts) == 1:
        return parts[0]
    return CompositeProver(theory, parts)
