"""Posteriors, coverage and the next observation against brute force on random small models.

Random SAMs and random typed models (the generators of the diagnosis property tests)
with random priors: every reported posterior equals ``P(D) / Z`` with ``Z`` summed over
every consistent fault set; the coverage is their sum; the diagnoses come most
probable first; and the first atom ``--next`` names is one of least expected entropy
computed from the definitions.
"""

from __future__ import annotations

import dataclasses
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mbd
from mbd.models.model import Model
from mbd.ranking.observable import is_internal
from mbd.ranking.posterior import TOLERANCE
from tests.budget import examples

from ..search.test_diagnosis_against_bruteforce import random_sam, random_typed
from .brute_ranking import expected_entropy, posteriors


def want_coverage(posteriors_: list[float]) -> float:
    return min(1.0, sum(posteriors_))


SETTINGS = settings(max_examples=examples(80), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def with_priors(model: Model, rng: random.Random) -> dict[str, float]:
    priors: dict[str, float] = {}
    for name, component in list(model.components.items()):
        p = rng.choice([0.01, 0.05, 0.1, 0.2, 0.3, round(rng.uniform(0.001, 0.45), 4)])
        priors[name] = p
        model.components[name] = dataclasses.replace(component, attributes={"prior": str(p)})
    return priors


def check(model: Model, observations: dict[str, bool], priors: dict[str, float], all_minimal: bool) -> None:
    diagnoser = mbd.Diagnoser(model)
    known = {k: v for k, v in observations.items() if k in diagnoser.theory.index}
    assert diagnoser.priors == priors
    result = diagnoser.diagnose(known, all_minimal=all_minimal)
    if result.size == 0:
        return
    diagnoser.rank(result, known)
    assert result.probabilities is not None and result.ranking is not None
    expected = posteriors(model, known, result.diagnoses, priors)
    # each posterior is an upper bound within the stated relative error (exact when all was weighed)
    error = result.ranking.error
    assert error <= TOLERANCE or not result.ranking.exact
    for got, want in zip(result.probabilities, expected):
        assert want * (1 - 1e-9) <= got <= want * (1 + error) * (1 + 1e-9) + 1e-15
    assert want_coverage(expected) <= result.ranking.coverage * (1 + 1e-9)
    assert result.ranking.coverage <= want_coverage(expected) * (1 + error) + 1e-12
    assert result.probabilities == sorted(result.probabilities, reverse=True)
    atoms = [a for a in diagnoser.theory.atoms[1:] if not is_internal(a) and a not in known]
    upcoming = diagnoser.next_observations(result, known, atoms)
    assert sorted(c.atom for c in upcoming) == sorted(atoms)
    if not upcoming:
        return
    weights = result.probabilities
    brute = {a: expected_entropy(model, known, result.diagnoses, weights, a) for a in atoms}
    for candidate in upcoming:
        assert candidate.expected_entropy == pytest.approx(brute[candidate.atom], abs=1e-9)
    assert brute[upcoming[0].atom] <= min(brute.values()) + 1e-9


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_random_sams_rank_like_bruteforce(seed: int, all_minimal: bool) -> None:
    rng = random.Random(seed)
    model, observations = random_sam(rng)
    check(model, observations, with_priors(model, rng), all_minimal)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.booleans(), st.booleans())
def test_random_typed_models_rank_like_bruteforce(seed: int, horn: bool, all_minimal: bool) -> None:
    rng = random.Random(seed)
    model, observations = random_typed(rng, horn_only=horn)
    check(model, observations, with_priors(model, rng), all_minimal)
