"""The posterior of each diagnosis by Bayes' rule, as in GDE (de Kleer and Williams 1987).

Assumptions (docs/ambiguity.md):

- components fail independently with their priors (:mod:`mbd.ranking.priors`),
  so a fault set ``F`` (exactly ``F`` abnormal, the rest normal) has the prior
  ``P(F) = prod(p(c), c in F) * prod(1 - p(c), c not in F)``;
- the observations are taken as one batch, and every fault set consistent with them
  explains them equally well (GDE's likelihood ``p(OBS | F)`` is 1 when ``F`` is
  consistent, 0 when not; GDE's ``1/m`` for an unpredicted value is applied to the
  *next* observation, :mod:`mbd.ranking.entropy`);
- so ``P(F | OBS) = P(F) / Z`` with ``Z`` the prior mass of every consistent fault set.

A diagnosis ``D`` the engine reports stands for the fault set "exactly ``D``".  Its
posterior is ``P(D) / Z``; the reported set covers ``sum(P(D)) / Z`` of the posterior
mass (the rest lies on larger fault sets, mostly supersets of the diagnoses).

``Z`` is summed level by level (fault sets of 0, 1, 2, ... components), each set
first tested against the known conflicts (a consistent set hits every conflict,
Definition 9) and then by a consistency check.  After level ``k`` the mass of every
larger set, consistent or not, is at most ``P(|F| > k)``, known exactly from the
priors (a Poisson-binomial tail).  The sum stops when that tail is at most
:data:`TOLERANCE` of the mass found (the posteriors are then exact to that relative
error), or when :data:`MAX_CANDIDATES` sets have been looked at (``exact`` False:
the posteriors are upper bounds, ``error`` says by how much at most).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Sequence

from mbd.ranking.consistency import Checker

__all__ = ["Ranking", "rank_diagnoses", "TOLERANCE", "MAX_CANDIDATES", "set_probability"]

#: Stop summing the consistent mass when what is left is at most this fraction of it.
TOLERANCE = 1e-2
#: At most this many candidate fault sets are looked at for the consistent mass.
MAX_CANDIDATES = 20000


@dataclass
class Ranking:
    """Diagnoses most probable first, with their posteriors (docs/ambiguity.md).

    ``order[i]`` is the index, in the list given to :func:`rank_diagnoses`, of the
    ``i``-th most probable diagnosis; ``probabilities[i]`` its posterior;
    ``coverage`` the posterior mass the diagnoses cover together; ``error`` the
    largest relative error of the posteriors (0 when every fault set was weighed);
    ``exact`` whether the sum met :data:`TOLERANCE`.
    """

    order: list[int]
    probabilities: list[float]
    priors: list[float]
    coverage: float
    error: float
    exact: bool
    candidates: int

    def normalized(self) -> list[float]:
        """The posteriors renormalised over the reported diagnoses (they sum to 1)."""
        total = sum(self.probabilities)
        if total <= 0:
            return [1.0 / len(self.probabilities)] * len(self.probabilities) if self.probabilities else []
        return [p / total for p in self.probabilities]

    def to_json(self) -> dict[str, Any]:
        if math.isnan(self.error):  # not weighed (coverage=False)
            return {"coverage": None, "error": None, "exact": False}
        return {"coverage": round(self.coverage, 9), "error": float(f"{self.error:.3g}"), "exact": self.exact}


def set_probability(faulty: frozenset[int], priors: Sequence[float]) -> float:
    """``P(F)``: exactly ``faulty`` abnormal, every other component normal.

    Computed as ``exp(log P({}) + sum of log(p/(1-p)) over F)``, the members' terms
    added in sorted order, so that fault sets with the same priors get exactly the
    same number (ties stay ties, whatever the components' positions)."""
    base = sum(math.log1p(-p) for p in priors)
    terms = sorted(math.log(priors[c]) - math.log1p(-priors[c]) for c in faulty)
    return math.exp(base + math.fsum(terms))


def _size_distribution(priors: Sequence[float]) -> list[float]:
    dist = [1.0]
    for p in priors:
        nxt = [0.0] * (len(dist) + 1)
        for j, q in enumerate(dist):
            nxt[j] += q * (1.0 - p)
            nxt[j + 1] += q * p
        dist = nxt
    return dist


def rank_diagnoses(
    checker: Checker,
    diagnoses: Sequence[frozenset[int]],
    conflicts: Sequence[frozenset[int]],
    priors: Sequence[float],
    *,
    max_candidates: int = MAX_CANDIDATES,
    tolerance: float = TOLERANCE,
    coverage: bool = True,
) -> Ranking:
    """Posteriors of ``diagnoses`` (component index sets) under the checker's observations.

    ``coverage`` False skips the consistent mass: the posteriors are then renormalised
    over the diagnoses given (``coverage`` 1, ``exact`` False), which is all the next
    measurement needs."""
    n = len(priors)
    weights = [set_probability(d, priors) for d in diagnoses]
    if not coverage:
        total = math.fsum(weights) or 1.0
        order = sorted(range(len(diagnoses)), key=lambda i: -weights[i])
        return Ranking(
            order, [weights[i] / total for i in order], [weights[i] for i in order], 1.0, float("nan"), False, 0
        )
    dist = _size_distribution(priors)
    tails = [sum(dist[k + 1 :]) for k in range(n + 1)]
    known = {d: w for d, w in zip(diagnoses, weights)}
    found = 0.0
    looked = 0
    exact = True
    level = -1
    for size in range(n + 1):
        stop = False
        for combo in itertools.combinations(range(n), size):
            looked += 1
            if looked > max_candidates:
                stop = True
                break
            faulty = frozenset(combo)
            if faulty in known:
                found += known[faulty]
                continue
            if any(not (faulty & c) for c in conflicts):
                continue
            if checker.consistent(faulty):
                found += set_probability(faulty, priors)
        if stop:
            exact = False
            break
        level = size
        if found > 0 and tails[size] <= tolerance * found:
            break
    tail = tails[level] if level >= 0 else 1.0
    # every level finished was summed completely; the unfinished mass is at most `tail`
    if found <= 0:
        found = sum(weights) or 1.0
    probabilities = [w / found for w in weights]
    error = tail / found
    # stable: ties keep the order given (the contract's: by size, then by names)
    order = sorted(range(len(diagnoses)), key=lambda i: -weights[i])
    return Ranking(
        order=order,
        probabilities=[probabilities[i] for i in order],
        priors=[weights[i] for i in order],
        coverage=min(1.0, sum(probabilities)),
        error=error if not math.isinf(error) else 1.0,
        exact=exact and error <= tolerance,
        candidates=looked,
    )
