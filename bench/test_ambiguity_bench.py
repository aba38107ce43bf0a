"""Ranking, the next observation and diagnosability on the seed's models.

- ``rank``: ``Diagnoser.diagnose`` then ``Diagnoser.rank`` (posteriors and their
  coverage) on the Figure 6.4 model (sam_models/robot.xml), the CAN-or-MO case;
  baseline: the diagnosis alone, in the same run;
- ``next``: the diagnosis, its ranking and ``next_observations`` over every
  unobserved atom; baseline: the diagnosis alone;
- ``analyze``: ``mbd analyze msl.xml --faults 2`` in-process (136 fault sets);
  baseline: ``--faults 1``.

The load average is printed beside each figure.

Run: ``pytest bench/test_ambiguity_bench.py --benchmark-only``
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import mbd
from mbd.models.compiler import compile_model
from mbd.ranking.diagnosability import analyze

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "sam_models" / "robot.xml"
OBS = json.loads((ROOT / "sam_models" / "obs" / "motion_only.json").read_text())["observations"]


def _load() -> str:
    return f"load average {os.getloadavg()[0]:.2f}"


@pytest.mark.parametrize("role", ["ours", "baseline"])
def test_rank_on_the_figure_6_4_model(benchmark, record_result, role: str) -> None:  # type: ignore[no-untyped-def]
    diagnoser = mbd.Diagnoser(mbd.load_model(ROBOT))

    def rank() -> mbd.DiagnosisResult:
        result = diagnoser.diagnose(OBS)
        if role == "ours":
            diagnoser.rank(result, OBS)
        return result

    result = benchmark(rank)
    assert result.diagnoses == ([["CAN"], ["MO"]])
    record_result("Figure 6.4 model, diagnose + rank", role, benchmark)
    print(_load())


@pytest.mark.parametrize("role", ["ours", "baseline"])
def test_next_on_the_figure_6_4_model(benchmark, record_result, role: str) -> None:  # type: ignore[no-untyped-def]
    diagnoser = mbd.Diagnoser(mbd.load_model(ROBOT))

    def next_observation() -> object:
        result = diagnoser.diagnose(OBS)
        if role == "ours":
            diagnoser.rank(result, OBS)
            return diagnoser.next_observations(result, OBS)[0].atom
        return result

    best = benchmark(next_observation)
    if role == "ours":
        assert best == "correct(CAN_1)"
    record_result("Figure 6.4 model, diagnose + rank + next", role, benchmark)
    print(_load())


@pytest.mark.parametrize("faults, role", [(2, "ours"), (1, "baseline")])
def test_analyze_msl(benchmark, record_result, faults: int, role: str) -> None:  # type: ignore[no-untyped-def]
    model = mbd.load_model(ROOT / "sam_models" / "msl.xml")
    theory = compile_model(model)
    analysis = benchmark.pedantic(lambda: analyze(model, theory, faults), rounds=5, iterations=1)
    assert len(analysis.faults) == (136 if faults == 2 else 16)
    record_result("msl.xml analyze --faults 2 (baseline 1)", role, benchmark)
    print(_load())
