"""Whole diagnoses in-process: the Figure 6.4 robot model and generated SAMs.

Each figure is a ``Diagnoser.diagnose`` call on a compiled model (the supervisor
compiles once).  The baseline in the same run is the same search over the
python-sat prover (``prover="sat"``), so the ratio shows what LTUR brings.

Two kinds of observation streams for the generated SAMs: ``stream``, a
supervisor's snapshots of one faulty system (each differs from the one before
in about 2 % of its observations: an observer that has not yet seen enough, one
that sees again), and ``cold``, alternating between two unrelated fault
scenarios, so that nothing carries over from one diagnosis to the next.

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


@pytest.mark.parametrize("prover, role", [("ltur", "ours"), ("sat", "baseline")])
@pytest.mark.parametrize("case", ["mo_deadlock", "can_deadlock", "laser_dead", "cycle"])
def test_figure_6_4_robot_model(benchmark, record_result, case: str, prover: str, role: str) -> None:  # type: ignore[no-untyped-def]
    """One fault case again and again, or ``cycle``: the three cases in turn."""
    diagnoser = mbd.Diagnoser(mbd.load_model(ROOT / "sam_models" / "robot.xml"), prover=prover)
    names = ["mo_deadlock", "can_deadlock", "laser_dead"] if case == "cycle" else [case]
    cases = [json.loads((ROOT / "sam_models" / "obs" / f"{name}.json").read_text())["observations"] for name in names]
    turn = [0]

    def diagnose() -> mbd.DiagnosisResult:
        turn[0] = (turn[0] + 1) % len(cases)
        return diagnoser.diagnose(cases[turn[0]])

    result = benchmark(diagnose)
    assert len(result.diagnoses) == 1
    record_result(f"Figure 6.4 model, {case}", role, benchmark)


def snapshots(model: mbd.Model, faults: int, stream: str) -> list[dict[str, bool]]:
    rng = random.Random(faults)
    faulty = set(rng.sample(sorted(model.components), faults))
    observations = simulate_faults(model, faulty, observe=0.5, seed=faults)
    if stream == "cold":
        others = set(rng.sample(sorted(model.components), faults))
        return [observations, simulate_faults(model, others, observe=0.5, seed=faults + 100)]
    names = sorted(k for k in observations if k.startswith("correct(") and observations[k])
    variants = []
    for _ in range(8):
        hidden = set(rng.sample(names, max(1, len(names) // 50)))
        variants.append({k: v for k, v in observations.items() if k not in hidden})
    return variants


@pytest.mark.parametrize("prover, role", [("ltur", "ours"), ("sat", "baseline")])
@pytest.mark.parametrize("stream", ["stream", "cold"])
@pytest.mark.parametrize("faults", [1, 2, 3])
@pytest.mark.parametrize("n", [100, 1000])
def test_generated_sam(benchmark, record_result, n: int, faults: int, stream: str, prover: str, role: str) -> None:  # type: ignore[no-untyped-def]
    model = layered_sam(n, seed=7)
    diagnoser = mbd.Diagnoser(model, prover=prover)
    variants = [diagnoser.validate(v) for v in snapshots(model, faults, stream)]
    turn = [0]

    def diagnose() -> mbd.DiagnosisResult:
        turn[0] = (turn[0] + 1) % len(variants)
        return diagnoser.diagnose(variants[turn[0]], validated=True)

    result = benchmark.pedantic(diagnose, rounds=16 if n >= 1000 else 40, iterations=1)
    assert result.diagnoses and all(len(d) <= faults for d in result.diagnoses)
    record_result(f"generated SAM {n}, {faults} fault(s), {stream}", role, benchmark)
