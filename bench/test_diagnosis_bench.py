"""Whole diagnoses in-process: the Figure 6.4 robot model and generated SAMs.

Each figure is a ``Diagnoser.diagnose`` call on a compiled model (the supervisor
compiles once).  The baseline in the same run is the same search over the
python-sat prover (``prover="sat"``), so the ratio shows what LTUR brings.

Run: ``pytest bench/test_diagnosis_bench.py --benchmark-only``
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

import mbd
from mbd.models.generate import layered_sam, simulate_faults

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("prover, role", [("auto", "ours"), ("sat", "baseline")])
@pytest.mark.parametrize("case", ["mo_deadlock", "can_deadlock", "laser_dead"])
def test_figure_6_4_robot_model(benchmark, record_result, case: str, prover: str, role: str) -> None:  # type: ignore[no-untyped-def]
    diagnoser = mbd.Diagnoser(mbd.load_model(ROOT / "sam_models" / "robot.xml"), prover=prover)
    observations = json.loads((ROOT / "sam_models" / "obs" / f"{case}.json").read_text())["observations"]
    result = benchmark(diagnoser.diagnose, observations)
    assert len(result.diagnoses) == 1
    record_result(f"Figure 6.4 model, {case}", role, benchmark)


@pytest.mark.parametrize("prover, role", [("auto", "ours"), ("sat", "baseline")])
@pytest.mark.parametrize("faults", [1, 2, 3])
@pytest.mark.parametrize("n", [100, 1000])
def test_generated_sam(benchmark, record_result, n: int, faults: int, prover: str, role: str) -> None:  # type: ignore[no-untyped-def]
    model = layered_sam(n, seed=7)
    rng = random.Random(faults)
    faulty = set(rng.sample(sorted(model.components), faults))
    observations = simulate_faults(model, faulty, observe=0.5, seed=faults)
    diagnoser = mbd.Diagnoser(model, prover=prover)
    result = benchmark.pedantic(diagnoser.diagnose, args=(observations,), rounds=5 if n >= 1000 else 20, iterations=1)
    assert result.diagnoses and all(len(d) <= faults for d in result.diagnoses)
    record_result(f"generated SAM {n}, {faults} fault(s)", role, benchmark)
