"""The next measurement by minimum expected entropy (de Kleer and Williams 1987, GDE).

Given diagnoses ``D`` with probabilities ``p(D)`` (the posteriors renormalised over
the reported set) and an unobserved Boolean atom ``a``, each diagnosis predicts ``a``
true only, false only, or leaves it open (:mod:`mbd.ranking.consistency`).  As in
GDE, the likelihood of observing ``a = v`` under ``D`` is 1 when ``D`` predicts
``v`` only, 0 when it predicts the other value only, and ``1/2`` when it leaves
``a`` open (an unpredicted value is taken uniformly over the atom's two values, so
an open diagnosis puts half its mass on each outcome).  Then

- ``P(a = v) = sum over D of p(D) * L(a = v | D)``;
- ``p(D | a = v) = p(D) * L(a = v | D) / P(a = v)``;
- ``H(a = v) = -sum p(D | a = v) log2 p(D | a = v)``;
- the expected entropy ``E(a) = sum over v of P(a = v) * H(a = v)``.

The atom of least expected entropy is the one to observe next (ties by name).  An
atom that no diagnosis constrains keeps the entropy as it is; one that splits the
mass in two equal, fully predicted halves lowers it by one bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from mbd.ranking.consistency import BOTH, FALSE, TRUE, Checker

__all__ = ["Candidate", "entropy", "expected_entropy", "rank_observations"]


@dataclass(frozen=True)
class Candidate:
    """One atom worth observing: its expected entropy and ``P(atom = true)``."""

    atom: str
    expected_entropy: float
    p_true: float


def entropy(weights: Sequence[float]) -> float:
    """Shannon entropy in bits of the distribution proportional to ``weights``."""
    total = sum(weights)
    if total <= 0:
        return 0.0
    out = 0.0
    for w in weights:
        if w > 0:
            q = w / total
            out -= q * math.log2(q)
    return out


def _likelihood(prediction: int, value: bool) -> float:
    if prediction == BOTH:
        return 0.5
    if prediction == (TRUE if value else FALSE):
        return 1.0
    return 0.0


def expected_entropy(probabilities: Sequence[float], predictions: Sequence[int]) -> tuple[float, float]:
    """``(E(a), P(a = true))`` for one atom, from each diagnosis' prediction of it."""
    out = 0.0
    p_true = 0.0
    for value in (True, False):
        weights = [p * _likelihood(pred, value) for p, pred in zip(probabilities, predictions)]
        mass = sum(weights)
        if value:
            p_true = mass
        if mass > 0:
            out += mass * entropy(weights)
    return out, p_true


def rank_observations(
    checker: Checker, diagnoses: Sequence[frozenset[int]], probabilities: Sequence[float], atoms: Sequence[str]
) -> list[Candidate]:
    """Every atom of ``atoms`` with its expected entropy, best (lowest) first, ties by name.

    ``probabilities`` sum to 1 over ``diagnoses``; the checker holds the observations.
    """
    atoms = sorted(set(atoms))
    table = [checker.predictions(d, atoms) for d in diagnoses]
    out: list[Candidate] = []
    for j, atom in enumerate(atoms):
        column = [row[j] for row in table]
        value, p_true = expected_entropy(probabilities, column)
        out.append(Candidate(atom, value, p_true))
    out.sort(key=lambda c: (round(c.expected_entropy, 12), c.atom))
    return out
