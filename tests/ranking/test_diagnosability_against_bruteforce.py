"""``mbd analyze`` against brute force on random small models.

For a random SAM or typed model and a random set of observable atoms, every
observation pattern (each assignment of the observable atoms) is tried with every
fault set of one or two components by the truth-table SAT reading of Definition 8:
a fault is detectable when some pattern it is consistent with makes the empty
diagnosis inconsistent; two faults are indistinguishable when they are consistent
with exactly the same patterns.
"""

from __future__ import annotations

import itertools
import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mbd
from mbd.models.model import Model
from mbd.ranking.diagnosability import analyze
from mbd.ranking.observable import is_internal
from tests.budget import examples

from ..search.bruteforce import BruteForce
from ..search.test_diagnosis_against_bruteforce import random_sam, random_typed

SETTINGS = settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def brute_patterns(model: Model, observable: list[str], fault: frozenset[str]) -> frozenset[tuple[bool, ...]]:
    brute = BruteForce(model, {})
    out = set()
    for bits in itertools.product((False, True), repeat=len(observable)):
        units = [brute._v(a) if b else -brute._v(a) for a, b in zip(observable, bits)]
        units += [brute._ab(c) if c in fault else -brute._ab(c) for c in brute.components]
        if brute.consistent(units):
            out.add(bits)
    return frozenset(out)


def check(model: Model, rng: random.Random, faults: int) -> None:
    theory = mbd.compile_model(model)
    atoms = [a for a in theory.atoms[1:] if not is_internal(a)]
    observable = sorted(rng.sample(atoms, min(len(atoms), rng.randint(0, 5))))
    analysis = analyze(model, theory, faults, observable=observable)
    names = list(model.components)
    sets = [frozenset([c]) for c in names]
    if faults == 2:
        sets += [frozenset(p) for p in itertools.combinations(names, 2)]
    normal = brute_patterns(model, observable, frozenset())
    patterns = {s: brute_patterns(model, observable, s) for s in sets}
    reports = {frozenset(r.fault): r for r in analysis.faults}
    assert set(reports) == set(sets)
    for s in sets:
        report = reports[s]
        assert report.detectable == bool(patterns[s] - normal), (s, observable)
        same = sorted((sorted(o) for o in sets if o != s and patterns[o] == patterns[s]), key=lambda f: (len(f), f))
        assert report.indistinguishable_from == same, (s, observable)
    # each suggestion splits exactly as many classes as it says
    classes: dict[frozenset[tuple[bool, ...]], list[frozenset[str]]] = {}
    for s in sets:
        classes.setdefault(patterns[s], []).append(s)
    for suggestion in analysis.suggestions[:3]:
        more = sorted(observable + [suggestion["observe"]])
        splits = sum(
            len({brute_patterns(model, more, s) for s in members}) - 1
            for members in classes.values()
            if len(members) > 1
        )
        assert suggestion["splits"] == splits


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 2]))
def test_random_sams_analyze_like_bruteforce(seed: int, faults: int) -> None:
    rng = random.Random(seed)
    model, _ = random_sam(rng)
    check(model, rng, faults)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.sampled_from([1, 2]), st.booleans())
def test_random_typed_models_analyze_like_bruteforce(seed: int, faults: int, horn: bool) -> None:
    rng = random.Random(seed)
    model, _ = random_typed(rng, horn_only=horn)
    check(model, rng, faults)
