"""Choosing the prover for a theory, and combining the Boolean and value parts.

Horn theories go to LTUR (:mod:`mbd.provers.ltur`), the rest to SAT
(:mod:`mbd.provers.sat`), with one exception measured in
``bench/test_diagnosis_bench.py``: an incremental LTUR node check beats a
python-sat call at every size (20 times at 1,000 components), and LTUR follows
a supervisor's changing snapshots by their differences (0.2 to 0.7 of SAT's
time at 100 and 1,000 components), but on tiny theories, where the search
makes a handful of checks, python-sat's C is as fast or faster (Figure 6.4
model: 28 to 65 us against 39 to 53 us; generated SAMs cross over between 30
and 50 components).  Horn theories with fewer than :data:`LTUR_MIN_COMPONENTS`
components go to SAT.
"""

from __future__ import annotations

from mbd.errors import UsageError
from mbd.logic.theory import Theory
from mbd.models.observations import Observations
from mbd.provers.ltur import LturProver
from mbd.provers.prover import Prover

__all__ = ["make_prover", "CompositeProver", "PROVERS", "LTUR_MIN_COMPONENTS"]

PROVERS = ("auto", "ltur", "sat")
#: Horn theories with at least this many components use LTUR under ``auto``.
LTUR_MIN_COMPONENTS = 40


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
    """The prover for ``theory``: ``auto`` (LTUR if Horn and not tiny, else SAT), ``ltur`` or ``sat``."""
    if prover not in PROVERS:
        raise UsageError(f"unknown prover {prover!r} (choose from {', '.join(PROVERS)})")
    parts: list[Prover] = []
    if theory.clauses or not theory.values:
        horn = theory.is_horn()
        if prover == "ltur" and not horn:
            raise UsageError("the LTUR prover needs a Horn theory; this model is not Horn")
        small = len(theory.components) < LTUR_MIN_COMPONENTS
        if prover == "sat" or (prover == "auto" and (not horn or small)):
            from mbd.provers.sat import SatProver  # python-sat's C solvers only when used (7 MB)

            parts.append(SatProver(theory))
        else:
            parts.append(LturProver(theory))
    if theory.values:
        from mbd.provers.values import ValueProver  # exact rational arithmetic only for value models

        parts.append(ValueProver(theory))
    if len(parts) == 1:
        return parts[0]
    return CompositeProver(theory, parts)
