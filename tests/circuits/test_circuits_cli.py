"""Circuits through the public API and the command line: mbd diagnose, engines agreeing."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

import mbd
from mbd.models.dxc import read_scenario_file

from .helpers import DXC, netlist_file, system_file


def run_mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.live
def test_mbd_diagnose_a_dxc_catalog_and_scenario_prints_the_ambiguity_group() -> None:
    scn = DXC / "scenarios" / "c432" / "c432.010.scn"
    done = run_mbd("diagnose", str(system_file("c432")), str(scn), "--engine", "maxsat", "--format", "json")
    assert done.returncode == 1, done.stderr
    answer = json.loads(done.stdout)
    truth = read_scenario_file(str(scn)).truth
    assert truth is not None and truth.diagnoses is not None
    assert {frozenset(d) for d in answer["diagnoses"]} == set(truth.diagnoses)
    assert answer["complete"] is True and answer["engine"] == "maxsat"
    assert answer["diagnoses"] == sorted(answer["diagnoses"], key=lambda d: (len(d), d))


@pytest.mark.live
def test_mbd_diagnose_a_bench_netlist_with_json_observations(tmp_path: Path) -> None:
    model = mbd.load_model(str(netlist_file("c432")))
    assert model.format == "bench"
    theory = mbd.compile_model(model)
    from mbd.circuits.netlist import circuit_of

    circuit = circuit_of(theory)
    assert circuit is not None
    rng = random.Random(432)
    inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
    faulty = theory.component_index["G223gat"]
    values = circuit.simulate(inputs, flips={faulty: 1})
    nominal = circuit.simulate(inputs)
    assert any(values[theory.index[o]] != nominal[theory.index[o]] for o in model.outputs)
    obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
    obs.update({o: bool(values[theory.index[o]]) for o in model.outputs})
    path = tmp_path / "obs.json"
    path.write_text(json.dumps({"observations": obs}))
    done = run_mbd("diagnose", str(netlist_file("c432")), str(path), "--format", "json")
    assert done.returncode == 1, done.stderr
    answer = json.loads(done.stdout)
    assert ["G223gat"] in answer["diagnoses"] and answer["complete"]
    assert all(len(d) == 1 for d in answer["diagnoses"])


def test_mbd_diagnose_accepts_readings_of_unconnected_ports(tmp_path: Path) -> None:
    """c2670 o1..o76 are unconnected in the catalog: their readings constrain nothing."""
    model = mbd.load_model(str(system_file("c2670")))
    theory = mbd.compile_model(model)
    assert "o1" in theory.index
    from mbd.circuits.netlist import circuit_of

    circuit = circuit_of(theory)
    assert circuit is not None
    values = circuit.simulate({a: 0 for a in circuit.primary_inputs})
    obs = {p: False for p in model.inputs}
    obs.update({o: bool(values.get(theory.index[o], 1)) for o in model.outputs})  # o1..o76 read true
    diagnoser = mbd.Diagnoser(model, engine="maxsat")
    result = diagnoser.diagnose(obs)
    assert result.consistent and result.diagnoses == [[]]


@pytest.mark.parametrize("circuit", ["74182", "74L85", "74283"])
def test_hs_dag_with_the_sat_prover_agrees_with_the_maxsat_engine(circuit: str) -> None:
    model = mbd.load_model(str(system_file(circuit)))
    hs_dag = mbd.Diagnoser(model, engine="hs-dag")
    maxsat = mbd.Diagnoser(model, engine="maxsat")
    files = sorted((DXC / "scenarios" / circuit).glob("*.scn"))
    for path in files[::2]:
        obs = read_scenario_file(str(path)).observations
        ours = maxsat.diagnose(obs)
        theirs = hs_dag.diagnose(obs, timeout=20)
        assert theirs.complete, path.name
        assert ours.diagnoses == theirs.diagnoses, path.name


def test_hs_dag_agrees_with_maxsat_on_random_faults_in_c17() -> None:
    from mbd.circuits.netlist import circuit_of
    from mbd.models.bench import parse_bench

    text = (
        "INPUT(1)\nINPUT(2)\nINPUT(3)\nINPUT(6)\nINPUT(7)\nOUTPUT(22)\nOUTPUT(23)\n"
        "10 = NAND(1, 3)\n11 = NAND(3, 6)\n16 = NAND(2, 11)\n19 = NAND(11, 7)\n"
        "22 = NAND(10, 16)\n23 = NAND(16, 19)\n"
    )
    model = parse_bench(text, "c17.bench")
    hs_dag = mbd.Diagnoser(model, engine="hs-dag")
    maxsat = mbd.Diagnoser(model, engine="maxsat")
    theory = maxsat.theory
    circuit = circuit_of(theory)
    assert circuit is not None
    rng = random.Random(17)
    for _ in range(30):
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        flips = {c: 1 for c in rng.sample(range(6), rng.choice([1, 2]))}
        values = circuit.simulate(inputs, flips=flips)
        obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
        obs.update({o: bool(values[theory.index[o]]) for o in model.outputs})
        assert hs_dag.diagnose(obs).diagnoses == maxsat.diagnose(obs).diagnoses
        assert hs_dag.diagnose(obs, all_minimal=True).diagnoses == maxsat.diagnose(obs, all_minimal=True).diagnoses
