"""Step 4 of the SAM compilation: a component is normal only when everything observed of it is correct.

The seed's spawned-process observer (Section 6.5) reports a process too many while
the component's outputs may stay correct; the process observation alone must then
point at the component.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mbd
from mbd.models.compiler import sam_clauses_text

from ..search.bruteforce import BruteForce

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


def _observations(name: str) -> dict[str, bool]:
    data: dict[str, dict[str, bool]] = json.loads((MODELS / "obs" / f"{name}.json").read_text())
    return data["observations"]


@pytest.mark.parametrize("prover", ["ltur", "sat"])
def test_spawned_wm_with_correct_outputs_is_diagnosed_as_wm(prover: str) -> None:
    model = mbd.load_model(MODELS / "robot.xml")
    observations = _observations("wm_spawned")
    assert observations["correct(WorldState)"] is True and observations["correct_processes(WM)"] is False
    result = mbd.Diagnoser(model, prover=prover).diagnose(observations, all_minimal=True)
    assert result.diagnoses == [["WM"]]
    assert result.diagnoses == BruteForce(model, observations).minimal_diagnoses()


@pytest.mark.parametrize("prover", ["ltur", "sat"])
def test_every_observation_correct_means_no_fault(prover: str) -> None:
    model = mbd.load_model(MODELS / "robot.xml")
    observations = {atom: True for atom in _observations("wm_spawned")}
    result = mbd.Diagnoser(model, prover=prover).diagnose(observations)
    assert result.consistent and result.diagnoses == [[]]
    assert BruteForce(model, observations).minimal_diagnoses() == [[]]


def test_exoneration_clause_holds_the_process_observation_only_where_processes_are_declared(
    tmp_path: Path,
) -> None:
    robot = sam_clauses_text(mbd.compile_model(mbd.load_model(MODELS / "robot.xml")))
    assert "correct(WorldState) and correct_processes(WM) implies not AB(WM)" in robot
    plain = tmp_path / "plain.xml"
    plain.write_text('<model name="plain"><component name="A"><output connection="a"/></component></model>')
    text = sam_clauses_text(mbd.compile_model(mbd.load_model(plain)))
    assert "correct(a) implies not AB(A)" in text
    assert not any("correct_processes(A) implies not AB(A)" in line for line in text)
