"""Shared paths and an independent consistency check for the circuit tests."""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Iterable

import pytest

from mbd.circuits.netlist import Circuit
from mbd.logic.theory import Theory

__all__ = ["SHARED", "DXC", "ISCAS", "GENERATED", "HIGH", "needs_shared", "consistent_by_simulation",
           "dxc_system", "high_scenario"]

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("MBD_BENCHMARKS", REPO / ".." / "shared" / "benchmarks"))
DXC = SHARED / "dxc"
ISCAS = SHARED / "iscas85"
GENERATED = REPO / "bench" / "dxc" / "scenarios"
HIGH = REPO / "bench" / "dxc" / "high"

needs_shared = pytest.mark.skipif(not (DXC / "systems").is_dir() or not ISCAS.is_dir(),
                                  reason="../shared/benchmarks is not present")


def dxc_system(circuit: str) -> Path:
    """The DXC system catalog of a circuit (the one place that says where catalogs live)."""
    return DXC / "systems" / f"{circuit}.xml"


def high_scenario(name: str) -> tuple[Path, Path]:
    """A generated high-cardinality scenario: its ``.scn`` and its ``.group.json``."""
    circuit = name.split(".")[0]
    scn = HIGH / circuit / f"{name}.scn"
    return scn, scn.with_suffix(".group.json")


def consistent_by_simulation(theory: Theory, circuit: Circuit, observations: dict[str, bool],
                             gates: Iterable[str]) -> bool:
    """Weak fault model, by brute force: some output values of ``gates`` reproduce every reading."""
    chosen = [theory.component_index[g] for g in gates]
    inputs = {a: int(observations[theory.atoms[a]]) for a in circuit.primary_inputs}
    checks = [(theory.index[n], int(v)) for n, v in observations.items()
              if theory.index.get(n) in circuit.driver]
    for values in itertools.product((0, 1), repeat=len(chosen)):
        result = circuit.simulate(inputs, 1, forced={c: (1, v) for c, v in zip(chosen, values)})
        if all(result[a] == v for a, v in checks):
            return True
    return False
