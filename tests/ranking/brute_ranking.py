"""Brute-force posteriors and expected entropies: every fault set weighed, every outcome tried.

Shares nothing with :mod:`mbd.ranking` but the model: the consistency of a fault set
is the truth-table SAT reading of :mod:`tests.search.bruteforce`.
"""

from __future__ import annotations

import itertools
import math

from mbd.models.model import Model

from ..search.bruteforce import BruteForce


def prior(faulty: frozenset[str], priors: dict[str, float]) -> float:
    out = 1.0
    for name, p in priors.items():
        out *= p if name in faulty else 1 - p
    return out


def consistent_mass(brute: BruteForce, priors: dict[str, float]) -> float:
    total = 0.0
    names = list(priors)
    for size in range(len(names) + 1):
        for combo in itertools.combinations(names, size):
            faulty = frozenset(combo)
            if brute.is_diagnosis(faulty):
                total += prior(faulty, priors)
    return total


def posteriors(
    model: Model, observations: dict[str, bool], diagnoses: list[list[str]], priors: dict[str, float]
) -> list[float]:
    brute = BruteForce(model, observations)
    z = consistent_mass(brute, priors)
    return [prior(frozenset(d), priors) / z for d in diagnoses]


def expected_entropy(
    model: Model, observations: dict[str, bool], diagnoses: list[list[str]], weights: list[float], atom: str
) -> float:
    """GDE's expected entropy of observing ``atom``, straight from the definitions."""
    total = sum(weights)
    p = [w / total for w in weights]
    can = {}
    for value in (True, False):
        brute = BruteForce(model, {**observations, atom: value})
        can[value] = [brute.is_diagnosis(frozenset(d)) for d in diagnoses]
    out = 0.0
    for value in (True, False):
        like = [(0.5 if can[True][i] and can[False][i] else (1.0 if can[value][i] else 0.0)) for i in range(len(p))]
        joint = [pi * li for pi, li in zip(p, like)]
        mass = sum(joint)
        if mass > 0:
            out -= sum(j * math.log2(j / mass) for j in joint if j > 0)
    return out
