"""Random reconvergent circuits: the engine's minimum-cardinality groups against brute force.

The search over dominator-region roots, the region expansion and the
simulation-only search at cardinalities 1-3 are exact only if every argument
about regions and flips holds; these circuits (random gate kinds, fan-out and
reconvergence, some internal nets observed) test that against an independent
brute force over every gate set, and the dominator regions against their
definition by path enumeration.
"""

from __future__ import annotations

import itertools

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from mbd.circuits.netlist import Circuit, circuit_of, compile_circuit
from mbd.circuits.parallel import FaultSimulator
from mbd.logic.theory import Theory
from mbd.models.bench import parse_bench
from mbd.search import maxsat
from mbd.search.maxsat import MaxSatEngine
from tests.budget import examples

from .helpers import consistent_by_simulation

KINDS = ("AND", "NAND", "OR", "NOR", "XOR", "XNOR", "NOT", "BUFF")


@st.composite
def circuits(draw: st.DrawFn) -> tuple[str, list[str], list[str]]:
    """A random acyclic netlist in .bench form, its inputs and its outputs."""
    inputs = [f"i{k}" for k in range(draw(st.integers(2, 5)))]
    nets = list(inputs)
    lines = []
    gates = []
    for number in range(draw(st.integers(3, 13))):
        kind = draw(st.sampled_from(KINDS))
        arity = 1 if kind in ("NOT", "BUFF") else draw(st.integers(2, 3))
        ins = draw(
            st.lists(st.sampled_from(nets), min_size=arity, max_size=arity, unique=True)
            if len(nets) >= arity
            else st.just(nets[:1] * arity)
        )
        name = f"g{number}"
        lines.append(f"{name} = {kind}({', '.join(ins)})")
        nets.append(name)
        gates.append(name)
    read = {a for line in lines for a in line.split("(", 1)[1].rstrip(")").split(", ")}
    outputs = [g for g in gates if g not in read]
    outputs += [g for g in gates if g not in outputs and draw(st.booleans()) and draw(st.booleans())]
    text = "".join(f"INPUT({i})\n" for i in inputs) + "".join(f"OUTPUT({o})\n" for o in outputs)
    return text + "\n".join(lines) + "\n", inputs, outputs


def minimum_group(theory: Theory, circuit: Circuit, obs: dict[str, bool]) -> list[frozenset[int]]:
    names = theory.components
    for size in range(len(names) + 1):
        found = [
            frozenset(s)
            for s in itertools.combinations(range(len(names)), size)
            if consistent_by_simulation(theory, circuit, obs, [names[i] for i in s])
        ]
        if found:
            return sorted(found, key=lambda d: (len(d), sorted(d)))
    raise AssertionError("every gate abnormal explains anything")


def dominators_by_paths(circuit: Circuit, observed: set[int]) -> dict[int, set[int]]:
    """Gate -> the gates on every path from it to an observed net (its own output unobserved)."""
    paths: dict[int, list[frozenset[int]]] = {}
    for component in reversed(circuit.order):
        out = circuit.gates[component].output
        mine: list[frozenset[int]] = [frozenset()] if out in observed else []
        for reader in circuit.readers.get(out, ()):
            mine += [p | {reader} for p in paths[reader]]
        paths[component] = mine
    out_of: dict[int, set[int]] = {}
    for component, mine in paths.items():
        if not mine or circuit.gates[component].output in observed:
            out_of[component] = set()
        else:
            out_of[component] = set(frozenset.intersection(*mine))
    return out_of


@given(circuits(), st.randoms(use_true_random=False), st.integers(1, 4))
@settings(max_examples=examples(120), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_minimum_cardinality_groups_of_random_circuits_equal_brute_force(
    drawn: tuple[str, list[str], list[str]], rng: object, faults: int
) -> None:
    text, inputs, outputs = drawn
    theory = compile_circuit(parse_bench(text, "r.bench"))
    circuit = circuit_of(theory)
    assert circuit is not None
    values_in = {theory.index[p]: rng.getrandbits(1) for p in inputs}  # type: ignore[attr-defined]
    chosen = rng.sample(range(len(theory.components)), min(faults, len(theory.components)))  # type: ignore[attr-defined]
    values = circuit.simulate(values_in, flips={c: 1 for c in chosen})
    obs = {p: bool(values_in[theory.index[p]]) for p in inputs}
    obs.update({p: bool(values[theory.index[p]]) for p in outputs})
    expected = minimum_group(theory, circuit, obs)
    engine = MaxSatEngine(theory)
    result = engine.diagnose(obs)
    assert result.complete
    assert result.diagnoses == expected
    assert result.group.size == len(expected)
    # At cardinality 3 the frontier is covered by simulation when small; without that
    # shortcut, SAT finds the roots to expand and proves that none is left.
    saved = maxsat.FRONTIER_LANES
    try:
        maxsat.FRONTIER_LANES = 0
        by_sat = engine.diagnose(obs)
    finally:
        maxsat.FRONTIER_LANES = saved
    assert by_sat.complete and by_sat.diagnoses == expected


@given(circuits())
@settings(max_examples=examples(120), deadline=None)
def test_dominator_regions_match_their_definition_by_paths(drawn: tuple[str, list[str], list[str]]) -> None:
    text, _, outputs = drawn
    theory = compile_circuit(parse_bench(text, "r.bench"))
    circuit = circuit_of(theory)
    assert circuit is not None
    observed = {theory.index[o] for o in outputs}
    root = FaultSimulator(circuit).regions(tuple(sorted(observed)))
    dominators = dominators_by_paths(circuit, observed)
    for component, doms in dominators.items():
        if not doms:
            assert root[component] == component
            continue
        # The root is the dominator that no other gate dominates: the last on every path.
        outermost = [d for d in doms if not dominators[d] & doms]
        assert root[component] == outermost[0] and len(outermost) == 1


@given(circuits(), st.randoms(use_true_random=False), st.integers(1, 12))
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_three_gate_diagnoses_through_many_bases_side_by_side_equal_brute_force(
    drawn: tuple[str, list[str], list[str]], rng: object, lane_limit: int
) -> None:
    """``FaultSimulator.triples`` finds, at minimum cardinality 3, every triple through a base.

    The bases are taken in order, each with the candidates not yet taken as
    partners, so the union is every three-gate diagnosis meeting the bases;
    a small lane limit splits the bases into many chunks and the grids into
    many passes.  A deadline that falls part way returns only diagnoses, and
    says how many bases were searched to the end.
    """
    text, inputs, outputs = drawn
    theory = compile_circuit(parse_bench(text, "r.bench"))
    circuit = circuit_of(theory)
    assert circuit is not None
    n = len(theory.components)
    if n < 3:
        return
    values_in = {theory.index[p]: rng.getrandbits(1) for p in inputs}  # type: ignore[attr-defined]
    chosen = rng.sample(range(n), 3)  # type: ignore[attr-defined]
    values = circuit.simulate(values_in, flips={c: 1 for c in chosen})
    obs = {p: bool(values_in[theory.index[p]]) for p in inputs}
    obs.update({p: bool(values[theory.index[p]]) for p in outputs})
    expected = minimum_group(theory, circuit, obs)
    event(f"minimum cardinality {len(expected[0])}")
    if len(expected[0]) != 3:
        return
    simulator = FaultSimulator(circuit)
    simulator.lane_limit = lane_limit
    checks = [(theory.index[p], obs[p]) for p in outputs]
    ctx = simulator.prepare({a: bool(values_in[a]) for a in circuit.primary_inputs}, checks)
    assert ctx is not None
    bases = rng.sample(range(n), rng.randint(1, n))  # type: ignore[attr-defined]
    found, done = simulator.triples(ctx, bases, set(range(n)))
    assert done == len(bases)
    assert sorted(found, key=sorted) == sorted((d for d in expected if d & set(bases)), key=sorted)
    calls = iter(range(1_000_000))
    stop = rng.randint(0, 3)  # type: ignore[attr-defined]
    cut, done = simulator.triples(ctx, bases, set(range(n)), expired=lambda: next(calls) >= stop)
    assert set(cut) <= set(expected) and 0 <= done <= len(bases)
    assert {d for d in expected if d & set(bases[:done])} <= set(cut)
