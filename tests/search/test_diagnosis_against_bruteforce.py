"""HS-DAG with LTUR and SAT against the brute-force reading of Definition 8.

Random SAMs (Definition 11) with random observations of connections and process
counts, and random typed-component models (Chapter 7 style) with random rules,
in both modes (minimum cardinality and all minimal).  Every reported conflict
must be a conflict (Definition 9) and minimal.
"""

from __future__ import annotations

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mbd
from mbd.logic.formula import And, Atom, Const, Formula, Iff, Implies, Not, Or
from mbd.models.model import Component, Connection, Location, Model, Output, Rule
from tests.budget import examples

from .bruteforce import BruteForce

SETTINGS = settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def random_sam(rng: random.Random) -> tuple[Model, dict[str, bool]]:
    n = rng.randint(1, 6)
    names = [f"C{i}" for i in range(n)]
    connections: list[str] = []
    model = Model(name="random-sam", source="<random>")
    for name in names:
        outputs = []
        for _ in range(rng.randint(0, 2)):
            e = f"e{len(connections)}"
            inputs = tuple(rng.sample(connections, rng.randint(0, min(2, len(connections)))))
            connections.append(e)
            outputs.append(Output(e, inputs))
        model.components[name] = Component(name=name, processes=1, outputs=tuple(outputs))
    for e in connections:
        model.connections[e] = Connection(e)
    observations: dict[str, bool] = {}
    for e in connections:
        if rng.random() < 0.7:
            observations[f"correct({e})"] = rng.random() < 0.6
    for name in names:
        if rng.random() < 0.4:
            observations[f"correct_processes({name})"] = rng.random() < 0.7
    return model, observations


def random_formula(rng: random.Random, atoms: list[str], depth: int) -> Formula:
    if depth == 0 or rng.random() < 0.3:
        if rng.random() < 0.05:
            return Const(rng.random() < 0.5)
        return Atom(rng.choice(atoms))
    kind = rng.choice(["not", "and", "or", "implies", "iff", "implies", "and"])
    if kind == "not":
        return Not(random_formula(rng, atoms, depth - 1))
    left, right = random_formula(rng, atoms, depth - 1), random_formula(rng, atoms, depth - 1)
    if kind == "and":
        return And((left, right))
    if kind == "or":
        return Or((left, right))
    if kind == "implies":
        return Implies(left, right)
    return Iff(left, right)


def random_typed(rng: random.Random, horn_only: bool) -> tuple[Model, dict[str, bool]]:
    atoms = [f"p{i}" for i in range(rng.randint(2, 6))]
    n = rng.randint(1, 5)
    model = Model(name="random-typed", source="<random>")
    for i in range(n):
        model.components[f"k{i}"] = Component(name=f"k{i}", type="t")
    for _ in range(rng.randint(1, 6)):
        if horn_only:
            body = rng.sample(atoms, rng.randint(0, 2))
            head: Formula = Atom(rng.choice(atoms)) if rng.random() < 0.8 else Const(False)
            formula: Formula = Implies(And(tuple(Atom(b) for b in body)), head) if body else head
        else:
            # rules may name AB atoms too, so that Definition 8's AB(D) matters
            vocabulary = atoms + [f"AB(k{rng.randrange(n)})" for _ in range(rng.choice((0, 0, 1, 2, 3)))]
            formula = random_formula(rng, vocabulary, 3)
        guard = rng.choice([None] + list(model.components))
        model.rules.append(Rule(text="", formula=formula, guard=guard, location=Location("<random>")))
    observations = {a: rng.random() < 0.5 for a in atoms if rng.random() < 0.5}
    return model, observations


def check(model: Model, observations: dict[str, bool], engine: str = "hs-dag") -> None:
    theory = mbd.compile_model(model)
    known = {k: v for k, v in observations.items() if k in theory.index}
    brute = BruteForce(model, known)
    for prover in ("ltur", "sat") if theory.is_horn() else ("sat",):
        check_with(mbd.Diagnoser(model, engine=engine, prover=prover), brute, known, model)


def check_with(diagnoser: mbd.Diagnoser, brute: BruteForce, known: dict[str, bool], model: Model) -> None:
    minimum = diagnoser.diagnose(known)
    assert minimum.diagnoses == brute.minimum_diagnoses(), (model, known)
    assert minimum.complete
    everything = diagnoser.diagnose(known, all_minimal=True)
    assert everything.diagnoses == brute.minimal_diagnoses(), (model, known)
    bounded = diagnoser.diagnose(known, all_minimal=True, max_card=1)
    assert bounded.diagnoses == brute.minimal_diagnoses(max_card=1)
    for result in (minimum, everything):
        for conflict in result.conflicts:
            normal = frozenset(conflict)
            assert brute.is_conflict(normal), conflict
            for member in normal:
                assert not brute.is_conflict(normal - {member}), ("not minimal", conflict)
    assert minimum.consistent == (brute.minimum_diagnoses() == [[]])


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_random_sams_match_bruteforce_with_ltur(seed: int) -> None:
    model, observations = random_sam(random.Random(seed))
    assert mbd.compile_model(model).is_horn()
    check(model, observations)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_random_horn_typed_models_match_bruteforce(seed: int) -> None:
    model, observations = random_typed(random.Random(seed), horn_only=True)
    check(model, observations)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_random_typed_models_match_bruteforce_with_sat(seed: int) -> None:
    model, observations = random_typed(random.Random(seed), horn_only=False)
    check(model, observations)
