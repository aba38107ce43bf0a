"""The MaxSAT engine: exact minimum-cardinality groups, all minimal diagnoses, limits, reuse."""

from __future__ import annotations

import itertools
import random
import time

import pytest

from mbd.circuits.netlist import circuit_of, compile_circuit
from mbd.logic.theory import Theory
from mbd.models.bench import parse_bench
from mbd.models.gates import encode_gate
from mbd.models.model import Component
from mbd.search.maxsat import MaxSatEngine, PlainRc2Engine

from ..circuits.helpers import consistent_by_simulation

C17 = """INPUT(1)\nINPUT(2)\nINPUT(3)\nINPUT(6)\nINPUT(7)\nOUTPUT(22)\nOUTPUT(23)
10 = NAND(1, 3)\n11 = NAND(3, 6)\n16 = NAND(2, 11)\n19 = NAND(11, 7)\n22 = NAND(10, 16)\n23 = NAND(16, 19)
"""

# A small circuit with every gate kind and wide gates.
MIXED = """INPUT(a)\nINPUT(b)\nINPUT(c)\nINPUT(d)\nOUTPUT(y1)\nOUTPUT(y2)\nOUTPUT(y3)
n1 = AND(a, b, c)\nn2 = OR(b, c, d)\nn3 = XOR(a, c, d)\nn4 = NOR(n1, d)\nn5 = NOT(n2)
n6 = XNOR(n3, b)\nn7 = BUFF(n4)\ny1 = NAND(n5, n6, n7)\ny2 = OR(n1, n6)\ny3 = XOR(n7, n3)
"""


def brute_force(theory: Theory, observations: dict[str, bool]) -> list[frozenset[int]]:
    """All subset-minimal diagnoses by checking every gate set (independent of SAT)."""
    circuit = circuit_of(theory)
    assert circuit is not None
    names = theory.components
    diagnoses: list[frozenset[int]] = []
    for size in range(len(names) + 1):
        for subset in itertools.combinations(range(len(names)), size):
            candidate = frozenset(subset)
            if any(d <= candidate for d in diagnoses):
                continue
            if consistent_by_simulation(theory, circuit, observations, [names[i] for i in subset]):
                diagnoses.append(candidate)
    return diagnoses


def random_observations(theory: Theory, netlist: str, rng: random.Random) -> dict[str, bool]:
    model = parse_bench(netlist, "x.bench")
    circuit = circuit_of(theory)
    assert circuit is not None
    inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
    flips = {c: 1 for c in rng.sample(range(len(theory.components)), rng.choice([1, 2, 3]))}
    values = circuit.simulate(inputs, flips=flips)
    obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
    obs.update({p: bool(values[theory.index[p]]) for p in model.outputs})
    return obs


@pytest.mark.parametrize("netlist", [C17, MIXED], ids=["c17", "mixed"])
def test_minimum_cardinality_group_equals_brute_force_on_random_faults(netlist: str) -> None:
    theory = compile_circuit(parse_bench(netlist, "x.bench"))
    engine = MaxSatEngine(theory)  # one engine, many scenarios: solver reuse
    sat_only = MaxSatEngine(theory, simulate=False)
    rng = random.Random(7)
    for _ in range(40):
        obs = random_observations(theory, netlist, rng)
        minimal = brute_force(theory, obs)
        smallest = min(len(d) for d in minimal)
        expected = sorted((d for d in minimal if len(d) == smallest), key=lambda d: (len(d), sorted(d)))
        assert engine.diagnose(obs).diagnoses == expected
        assert sat_only.diagnose(obs).diagnoses == expected
        assert PlainRc2Engine(theory).diagnose(obs).diagnoses == expected


@pytest.mark.parametrize("netlist", [C17, MIXED], ids=["c17", "mixed"])
def test_all_minimal_diagnoses_equal_brute_force(netlist: str) -> None:
    theory = compile_circuit(parse_bench(netlist, "x.bench"))
    engine = MaxSatEngine(theory)
    rng = random.Random(11)
    for _ in range(25):
        obs = random_observations(theory, netlist, rng)
        expected = sorted(brute_force(theory, obs), key=lambda d: (len(d), sorted(d)))
        result = engine.diagnose(obs, all_minimal=True)
        assert result.complete and result.diagnoses == expected
        capped = engine.diagnose(obs, all_minimal=True, max_card=2)
        assert capped.diagnoses == [d for d in expected if len(d) <= 2]


def test_engine_works_on_a_theory_built_from_encode_gate() -> None:
    theory = Theory()
    encode_gate(theory, Component("g1", "and", ports={"inputs": "a b", "output": "x"}))
    encode_gate(theory, Component("g2", "not", ports={"inputs": "x", "output": "y"}))
    engine = MaxSatEngine(theory)
    assert engine.diagnose({"a": True, "b": True, "y": False}).diagnoses == [frozenset()]
    result = engine.diagnose({"a": True, "b": True, "y": True})
    assert result.diagnoses == [frozenset({0}), frozenset({1})] and result.engine == "maxsat"
    assert "seconds" in result.stats and "sat_calls" in result.stats


def test_unobserved_gates_are_never_blamed() -> None:
    """Cone of influence: a gate whose output reaches no observed net is assumed normal."""
    theory = compile_circuit(parse_bench("INPUT(a)\nOUTPUT(y)\nOUTPUT(z)\ny = NOT(a)\nz = BUFF(a)\n", "x.bench"))
    engine = MaxSatEngine(theory)
    result = engine.diagnose({"a": True, "y": True}, all_minimal=True)
    assert result.diagnoses == [frozenset({theory.component_index["y"]})]


def test_a_cardinality_limit_below_the_minimum_reports_incomplete() -> None:
    theory = compile_circuit(parse_bench(C17, "c17.bench"))
    engine = MaxSatEngine(theory)
    # both outputs wrong: at least one fault, so none within a limit of 0
    obs = {"1": False, "2": False, "3": False, "6": False, "7": False, "22": True, "23": True}
    result = engine.diagnose(obs, max_card=0)
    assert result.diagnoses == [] and not result.complete


def test_a_passed_deadline_returns_incomplete_without_error() -> None:
    theory = compile_circuit(parse_bench(MIXED, "x.bench"))
    engine = MaxSatEngine(theory, simulate=False)
    obs = random_observations(theory, MIXED, random.Random(3))
    result = engine.diagnose(obs, deadline=time.perf_counter() - 1)
    assert not result.complete
    again = engine.diagnose(obs)  # the interrupt is cleared for the next scenario
    assert again.complete and again.diagnoses


def test_triple_fault_groups_in_c880_equal_the_plain_rc2_groups() -> None:
    """Cardinality 3 on a real circuit: SAT over region roots, member expansion, region expansion."""
    from mbd.models.dxc import read_system

    from ..circuits.helpers import system_file

    model = read_system(str(system_file("c880")))
    theory = compile_circuit(model)
    circuit = circuit_of(theory)
    assert circuit is not None
    engine = MaxSatEngine(theory)
    rng = random.Random(5)
    outputs = [theory.index[o] for o in model.outputs]
    checked = 0
    while checked < 2:
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        flips = {c: 1 for c in rng.sample(range(len(theory.components)), 3)}
        values = circuit.simulate(inputs, flips=flips)
        obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
        obs.update({theory.atoms[a]: bool(values[a]) for a in outputs})
        result = engine.diagnose(obs)
        if result.stats["cardinality"] != 3:
            continue
        assert result.complete
        assert result.diagnoses == PlainRc2Engine(theory).diagnose(obs).diagnoses
        checked += 1
