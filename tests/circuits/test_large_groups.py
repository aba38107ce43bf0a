"""Huge ambiguity groups: compact answers, deadlines that hold, and agreement with plain RC2.

The scenarios are the generated high-cardinality ones (``bench/dxc/high``: 8-17
injected faults, minimum cardinality 5 or more); their catalogs are found
through ``helpers.system_file``.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time
from typing import Any

import pytest

import mbd
from mbd.circuits.netlist import circuit_of, compile_circuit
from mbd.models.dxc import read_scenario_file, read_system
from mbd.search.maxsat import PlainRc2Engine

from .helpers import consistent_by_simulation, high_scenario, system_file


def _scenario(name: str) -> tuple[mbd.Diagnoser, dict[str, bool], dict[str, Any]]:
    scn, group = high_scenario(name)
    diagnoser = mbd.Diagnoser(mbd.load_model(str(system_file(name.split(".")[0]))))
    return diagnoser, read_scenario_file(str(scn)).observations, json.loads(group.read_text())


@pytest.mark.slow
def test_a_million_diagnosis_group_is_answered_at_once_in_compact_form() -> None:
    diagnoser, obs, truth = _scenario("c880.005")
    result = diagnoser.diagnose(obs, timeout=60)
    assert result.complete and result.size == truth["size"] > 1_000_000
    assert len(result.groups) < 100  # the shape, at once
    theirs = truth["groups"]
    assert {n for p in result.groups for c in p for n in c} == {n for p in theirs for c in p for n in c}
    page = [d for _, d in zip(range(200), result.iter_diagnoses())]
    for diagnosis in page:  # each in the recorded group: one member in each choice of some product
        assert any(
            all(sum(1 for n in diagnosis if n in choice) == 1 for choice in p) and len(p) == len(diagnosis)
            for p in theirs
        )
    theory = diagnoser.theory
    circuit = circuit_of(theory)
    assert circuit is not None
    for diagnosis in page[:10]:
        assert len(diagnosis) == truth["min_cardinality"]
        assert consistent_by_simulation(theory, circuit, obs, diagnosis)
    assert len(result.expand(20)) == 20


def _c6288_triple() -> tuple[mbd.Diagnoser, dict[str, bool]]:
    """Three inverted gates of c6288 (the 16x16 multiplier) with no smaller diagnosis.

    Their groups hold tens of thousands of three-gate diagnoses and take
    seconds to complete: a large group that a 0.2 s deadline cuts short.
    """
    path = str(system_file("c6288"))
    model = read_system(path)
    diagnoser = mbd.Diagnoser(mbd.load_model(path))
    theory = diagnoser.theory
    circuit = circuit_of(theory)
    assert circuit is not None
    rng = random.Random(5)
    driven = [theory.index[o] for o in model.outputs if theory.index[o] in circuit.driver]
    while True:
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        faults = rng.sample(range(len(theory.components)), 3)
        values = circuit.simulate(inputs, flips={c: 1 for c in faults})
        nominal = circuit.simulate(inputs)
        if all(values[a] == nominal[a] for a in driven):
            continue
        obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
        obs.update({o: bool(values.get(theory.index[o], 0)) for o in model.outputs})
        if not diagnoser.diagnose(obs, max_card=2).size:
            return diagnoser, obs


@pytest.mark.slow
def test_a_timed_out_call_on_a_large_group_returns_what_it_has_marked_incomplete() -> None:
    diagnoser, obs = _c6288_triple()
    truth = {"min_cardinality": 3}
    started = time.perf_counter()
    result = diagnoser.diagnose(obs, timeout=0.2)
    wall = time.perf_counter() - started
    # The deadline bounds the whole call; the figure that must hold (50 ms) is measured in
    # bench/ on one idle core; here a loaded machine gets a wide margin.
    assert wall < 0.2 + 0.25, wall
    assert abs(float(result.stats["seconds"]) - wall) < 0.01
    assert not result.complete
    theory = diagnoser.theory
    circuit = circuit_of(theory)
    assert circuit is not None
    for diagnosis in [d for _, d in zip(range(20), result.iter_diagnoses())]:
        assert len(diagnosis) == truth["min_cardinality"]
        assert consistent_by_simulation(theory, circuit, obs, diagnosis)


@pytest.mark.parametrize("name", ["c499.001", "c499.009"])
def test_high_cardinality_groups_equal_the_plain_rc2_groups(name: str) -> None:
    scn, _ = high_scenario(name)
    theory = compile_circuit(read_system(str(system_file("c499"))))
    obs = read_scenario_file(str(scn)).observations
    diagnoser = mbd.Diagnoser(theory)
    ours = diagnoser.diagnose(obs)
    theirs = PlainRc2Engine(theory).diagnose(obs)
    assert ours.complete and theirs.complete
    names = theory.components
    assert {frozenset(d) for d in ours.diagnoses} == {frozenset(names[c] for c in d) for d in theirs.diagnoses}


@pytest.mark.live
def test_mbd_diagnose_json_carries_size_and_groups_and_max_diagnoses_caps_the_list() -> None:
    scn, group = high_scenario("c880.009")
    truth = json.loads(group.read_text())
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mbd",
            "diagnose",
            str(system_file("c880")),
            str(scn),
            "--format",
            "json",
            "--max-diagnoses",
            "5",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1, done.stderr
    answer = json.loads(done.stdout)
    assert answer["size"] == truth["size"] and len(answer["diagnoses"]) == 5
    assert {n for g in answer["groups"] for c in g["choices"] for n in c} == {
        n for p in truth["groups"] for c in p for n in c
    }
    assert sum(g["size"] for g in answer["groups"]) == answer["size"]
    text = subprocess.run(
        [sys.executable, "-m", "mbd", "diagnose", str(system_file("c880")), str(scn), "--max-diagnoses", "3"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert text.returncode == 1 and f"{truth['size']} minimum-cardinality diagnoses" in text.stdout
    assert f"{truth['size'] - 3} more" in text.stdout
