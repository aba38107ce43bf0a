"""Every shared DXC scenario with a ground truth, and every generated one, diagnosed exactly.

The shared ground truth (``ambiguityGroup``) is exact for every scenario whose
minimum cardinality is 1 or 2, and our group equals it there.  For 42 of its
scenarios with three or more faults it is not the complete minimum-cardinality
group of the catalog's own model (weak fault model): it omits diagnoses, and in
five scenarios it misses the whole minimum level (its ``minCardinality`` is
too high; in 74181.029 the injected fault set itself, of size 3, is absent
from a truth of cardinality 5).  For those, :data:`TRUTH_INCOMPLETE` lists
them, and the test checks instead that (a) every diagnosis the truth lists is
consistent, (b) our group contains a diagnosis the truth lacks, of cardinality
at most the truth's, that is consistent and subset-minimal by brute-force
simulation, and (c) the plain RC2 baseline, an independent encoding and
algorithm, returns exactly our group.

The fast loop (``tests/budget.py``) checks a sample of each catalog, spread over it; the
full suite checks every scenario.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mbd.circuits.netlist import circuit_of, compile_circuit
from mbd.circuits.scoring import m_utl
from mbd.models.dxc import read_scenario_file, read_system
from mbd.search.maxsat import MaxSatEngine, PlainRc2Engine
from tests.budget import sample

from .helpers import DXC, GENERATED, consistent_by_simulation, system_file

#: Scenarios of each catalog the fast loop checks.
FAST_SAMPLE = 8

SHARED_CIRCUITS = ("74182", "74283", "74L85", "74181", "c432")

#: Shared scenarios whose ground truth is not the exact minimum-cardinality group.
TRUTH_INCOMPLETE: dict[str, frozenset[str]] = {
    "74283": frozenset({"026"}),
    "74L85": frozenset({"022", "023"}),
    "74181": frozenset(
        {
            "023",
            "026",
            "029",
            "030",
            "031",
            "032",
            "033",
            "034",
            "035",
            "036",
            "037",
            "038",
            "039",
            "040",
            "041",
            "042",
            "044",
            "045",
            "046",
            "047",
            "048",
            "049",
            "050",
            "053",
        }
    ),
    "c432": frozenset(
        {"020", "027", "029", "030", "032", "033", "035", "036", "037", "038", "039", "041", "042", "043", "044"}
    ),
}


def _names(theory, diagnoses):
    return {frozenset(theory.components[c] for c in d) for d in diagnoses}


@pytest.mark.parametrize("circuit", SHARED_CIRCUITS)
def test_shared_scenarios_get_the_exact_minimum_cardinality_group(circuit: str) -> None:
    model = read_system(str(system_file(circuit)))
    theory = compile_circuit(model)
    circuit_net = circuit_of(theory)
    assert circuit_net is not None
    engine = MaxSatEngine(theory)
    checked = 0
    paths = sample(sorted((DXC / "scenarios" / circuit).glob("*.scn")), FAST_SAMPLE)
    for path in paths:
        scenario = read_scenario_file(str(path))
        truth = scenario.truth
        assert truth is not None
        if truth.timeout:
            continue
        assert truth.diagnoses is not None
        number = path.stem.split(".")[-1]
        obs = scenario.observations
        result = engine.diagnose(obs)
        assert result.complete
        ours = _names(theory, result.diagnoses)
        if number not in TRUTH_INCOMPLETE.get(circuit, frozenset()):
            assert ours == set(truth.diagnoses), path.name
        else:
            for diagnosis in truth.diagnoses:
                assert consistent_by_simulation(theory, circuit_net, obs, diagnosis), path.name
            missing = sorted(ours - set(truth.diagnoses), key=sorted)
            assert missing, path.name
            witness = missing[0]
            assert len(witness) <= (truth.min_cardinality or len(witness))
            assert consistent_by_simulation(theory, circuit_net, obs, witness)
            for gate in witness:
                assert not consistent_by_simulation(theory, circuit_net, obs, witness - {gate})
            assert _names(theory, PlainRc2Engine(theory).diagnose(obs).diagnoses) == ours, path.name
        checked += 1
    assert checked >= min(28, len(paths) // 2)


def test_the_scenario_normalization_factor_is_the_truth_scored_against_itself() -> None:
    for circuit in SHARED_CIRCUITS:
        gates = len(read_system(str(system_file(circuit))).components)
        for path in sorted((DXC / "scenarios" / circuit).glob("*.scn"))[::5]:
            scenario = read_scenario_file(str(path))
            if scenario.truth is None or scenario.truth.timeout:
                continue
            assert scenario.truth.diagnoses is not None
            truth = list(scenario.truth.diagnoses)
            assert m_utl(truth, truth, gates) == pytest.approx(scenario.normalization, abs=1e-7)


GENERATED_CIRCUITS = sample(sorted(p.name for p in GENERATED.glob("*") if p.is_dir()) if GENERATED.is_dir() else [], 5)


@pytest.mark.parametrize("circuit", GENERATED_CIRCUITS)
def test_generated_scenarios_get_their_exhaustive_ground_truth(circuit: str) -> None:
    model = read_system(str(system_file(circuit)))
    theory = compile_circuit(model)
    engine = MaxSatEngine(theory)
    files = sample(sorted((GENERATED / circuit).glob("*.scn")), 2)
    assert files
    for path in files:
        scenario = read_scenario_file(str(path))
        assert scenario.truth is not None and scenario.truth.diagnoses is not None
        result = engine.diagnose(scenario.observations)
        assert result.complete and _names(theory, result.diagnoses) == set(scenario.truth.diagnoses), path.name


def test_generated_scenarios_live_next_to_the_runner() -> None:
    assert Path(GENERATED).parent.name == "dxc"
