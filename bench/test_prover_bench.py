"""The consistency check HS-DAG makes at a node: incremental LTUR against python-sat.

On the same Horn SAM theory (a generated layered architecture, half its
connections observed, one faulty component), a node's check assumes every
component normal but the path's.  HS-DAG's successive checks differ by a few
assumptions: the benchmark alternates between the nodes {a} and {b}.  The
baseline is one python-sat (Glucose 4) call with the same assumptions.

Run: ``pytest bench/test_prover_bench.py --benchmark-only``
"""

from __future__ import annotations

import pytest
from pysat.solvers import Solver

from mbd.models.compiler import compile_model
from mbd.models.generate import layered_sam, simulate_faults
from mbd.provers.ltur import LturProver

SIZES = [10, 100, 1000, 10000]


def setup(n: int) -> tuple[object, dict[str, bool], int, int]:
    model = layered_sam(n, seed=n)
    faulty = f"C{n // 2}"
    observations = simulate_faults(model, {faulty}, observe=0.5, seed=n)
    theory = compile_model(model)
    a, b = theory.component_index[faulty], theory.component_index[f"C{n // 3}"]
    return theory, observations, a, b


@pytest.mark.parametrize("n", SIZES)
def test_node_check_incremental_ltur(benchmark, record_result, n: int) -> None:  # type: ignore[no-untyped-def]
    theory, observations, a, b = setup(n)
    prover = LturProver(theory)  # type: ignore[arg-type]
    prover.reset(observations)
    nodes = [frozenset({a}), frozenset({b})]
    turn = [0]

    def check() -> object:
        turn[0] ^= 1
        return prover.conflict(nodes[turn[0]])

    benchmark(check)
    record_result(f"node check, {n} components", "ours", benchmark)


@pytest.mark.parametrize("n", SIZES)
def test_node_check_python_sat(benchmark, record_result, n: int) -> None:  # type: ignore[no-untyped-def]
    theory, observations, a, b = setup(n)
    solver = Solver(name="glucose4", bootstrap_with=[list(c) for c in theory.clauses])  # type: ignore[attr-defined]
    obs = [theory.index[k] if v else -theory.index[k] for k, v in observations.items()]  # type: ignore[attr-defined]
    normal = [-x for x in theory.ab]  # type: ignore[attr-defined]
    nodes = [frozenset({a}), frozenset({b})]
    turn = [0]

    def check() -> object:
        turn[0] ^= 1
        path = nodes[turn[0]]
        ok = solver.solve(assumptions=obs + [lit for i, lit in enumerate(normal) if i not in path])
        return None if ok else solver.get_core()

    benchmark(check)
    solver.delete()
    record_result(f"node check, {n} components", "baseline", benchmark)


@pytest.mark.parametrize("n", [10, 1000])
def test_node_check_plain_ltur_from_scratch(benchmark, record_result, n: int) -> None:  # type: ignore[no-untyped-def]
    """A plain, non-incremental LTUR pass per check (for scale: what incrementality saves)."""
    theory, observations, a, b = setup(n)
    prover = LturProver(theory)  # type: ignore[arg-type]

    def check() -> object:
        prover.ready = False  # a full reset: nothing carried over from the last observations
        prover.reset(observations)
        return prover.conflict(frozenset({a}))

    benchmark(check)
    record_result(f"plain LTUR pass, {n} components", "ours", benchmark)
