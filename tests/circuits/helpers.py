"""Paths to the vendored circuit benchmarks and an independent consistency check (circuit, reader and search tests)."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Iterable

from mbd.circuits.netlist import Circuit
from mbd.logic.theory import Theory

__all__ = [
    "BENCHMARKS",
    "DXC",
    "ISCAS",
    "GENERATED",
    "HIGH",
    "system_file",
    "netlist_file",
    "high_scenario",
    "consistent_by_simulation",
]

REPO = Path(__file__).resolve().parents[2]
#: The benchmark data that ships with the repository (benchmarks/README.md).
BENCHMARKS = REPO / "benchmarks"
DXC = BENCHMARKS / "dxc"
ISCAS = BENCHMARKS / "iscas85"
GENERATED = REPO / "bench" / "dxc" / "scenarios"
HIGH = REPO / "bench" / "dxc" / "high"


def system_file(circuit: str) -> Path:
    """The DXC system catalog of ``circuit`` (stored xz-compressed)."""
    return DXC / "systems" / f"{circuit}.xml.xz"


def netlist_file(circuit: str) -> Path:
    """The ISCAS-85 ``.bench`` netlist of ``circuit`` (stored xz-compressed)."""
    return ISCAS / f"{circuit}.bench.xz"


def high_scenario(name: str) -> tuple[Path, Path]:
    """A generated high-cardinality scenario: its ``.scn`` and its ``.group.json``."""
    circuit = name.split(".")[0]
    scn = HIGH / circuit / f"{name}.scn"
    return scn, scn.with_suffix(".group.json")


def consistent_by_simulation(
    theory: Theory, circuit: Circuit, observations: dict[str, bool], gates: Iterable[str]
) -> bool:
    """Weak fault model, by brute force: some output values of ``gates`` reproduce every reading."""
    chosen = [theory.component_index[g] for g in gates]
    inputs = {a: int(observations[theory.atoms[a]]) for a in circuit.primary_inputs}
    checks = [(theory.index[n], int(v)) for n, v in observations.items() if theory.index.get(n) in circuit.driver]
    for values in itertools.product((0, 1), repeat=len(chosen)):
        result = circuit.simulate(inputs, 1, forced={c: (1, v) for c, v in zip(chosen, values)})
        if all(result[a] == v for a, v in checks):
            return True
    return False
