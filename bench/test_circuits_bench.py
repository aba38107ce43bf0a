"""Circuit diagnosis: the MaxSAT engine against the plain RC2 baseline on DXC scenarios.

Each benchmark round diagnoses every scenario of a circuit once, with the
engine built once per system (the DXC harness's protocol); the baseline is
plain RC2 enumeration (:class:`mbd.search.maxsat.PlainRc2Engine`) on the same
theory and scenarios.  The full per-circuit table with m_utl is
``python bench/dxc/run_dxc.py`` (see docs/circuits.md).

Run: ``pytest bench/test_circuits_bench.py --benchmark-only``
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mbd.circuits.netlist import compile_circuit
from mbd.models.dxc import read_scenario_file, read_system
from mbd.search.maxsat import MaxSatEngine, PlainRc2Engine

ROOT = Path(__file__).resolve().parents[1]
DXC = ROOT / "benchmarks" / "dxc"  # vendored: benchmarks/README.md
GENERATED = ROOT / "bench" / "dxc" / "scenarios"
CIRCUITS = ["74182", "74181", "c432", "c880", "c1908"]


def load(circuit: str) -> tuple[object, list[dict[str, bool]]]:
    theory = compile_circuit(read_system(str(DXC / "systems" / f"{circuit}.xml.xz")))
    folder = DXC / "scenarios" / circuit
    if not folder.is_dir():
        folder = GENERATED / circuit
    scenarios = [read_scenario_file(str(p)).observations for p in sorted(folder.glob("*.scn"))]
    return theory, scenarios


@pytest.mark.parametrize("circuit", CIRCUITS)
def test_dxc_scenarios_maxsat(benchmark, record_result, circuit: str) -> None:  # type: ignore[no-untyped-def]
    theory, scenarios = load(circuit)
    engine = MaxSatEngine(theory)  # type: ignore[arg-type]

    def run() -> int:
        return sum(len(engine.diagnose(obs).diagnoses) for obs in scenarios)

    benchmark.pedantic(run, rounds=3, iterations=1)
    record_result(f"dxc {circuit}, all scenarios", "ours", benchmark)


@pytest.mark.parametrize("circuit", CIRCUITS)
def test_dxc_scenarios_plain_rc2(benchmark, record_result, circuit: str) -> None:  # type: ignore[no-untyped-def]
    theory, scenarios = load(circuit)
    engine = PlainRc2Engine(theory)  # type: ignore[arg-type]

    def run() -> int:
        return sum(len(engine.diagnose(obs).diagnoses) for obs in scenarios)

    benchmark.pedantic(run, rounds=1, iterations=1)
    record_result(f"dxc {circuit}, all scenarios", "baseline", benchmark)
