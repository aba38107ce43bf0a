"""The seed's worked examples (Sections 6.1.2, 6.4, 6.5 and 7.3) as tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import mbd

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


def run(model: str, obs: str, prover: str = "auto", **options: Any) -> mbd.DiagnosisResult:
    observations = json.loads((MODELS / "obs" / f"{obs}.json").read_text())["observations"]
    diagnoser = mbd.Diagnoser(mbd.load_model(MODELS / f"{model}.xml"), prover=prover)
    return diagnoser.diagnose(observations, **options)


def test_polybox_minimum_cardinality_diagnoses_are_a1_and_m1() -> None:
    result = run("polybox", "polybox")
    assert result.diagnoses == [["A1"], ["M1"]]
    assert ["A1", "M1", "M2"] in result.conflicts
    assert ["A1", "A2", "M1", "M3"] in result.conflicts
    assert result.engine == "hs-dag+values"


def test_polybox_all_minimal_adds_the_double_faults() -> None:
    result = run("polybox", "polybox", all_minimal=True)
    assert result.diagnoses == [["A1"], ["M1"], ["A2", "M2"], ["M2", "M3"]]
    assert sorted(result.conflicts) == [["A1", "A2", "M1", "M3"], ["A1", "M1", "M2"]]


def test_blocked_drive_seen_by_vision_blames_environment_or_vision() -> None:
    assert run("drive_vision", "blocked_vision").diagnoses == [["env"], ["v"]]


def test_blocked_drive_seen_by_vision_all_minimal_adds_motor_and_encoder() -> None:
    result = run("drive_vision", "blocked_vision", all_minimal=True)
    assert result.diagnoses == [["env"], ["v"], ["m", "w"]]
    assert sorted(result.conflicts) == [["env", "m", "v"], ["env", "v", "w"]]


def test_blocked_drive_with_laser_blames_the_environment_alone() -> None:
    assert run("drive_laser", "blocked_laser").diagnoses == [["env"]]


@pytest.mark.parametrize("prover", ["ltur", "sat"])
def test_blocked_drive_with_laser_all_minimal(prover: str) -> None:
    result = run("drive_laser", "blocked_laser", prover, all_minimal=True)
    assert result.diagnoses == [["env"], ["l", "v"], ["m", "w"]]
    # The seed also lists {l, env, v} as a conflict.  Under Definition 9 it is not one:
    # with l, env and v normal but m and w free, the wheels may stand still and the
    # robot not move, which is consistent.  The definitions win.
    assert ["env", "l", "v"] not in result.conflicts
    for conflict in (["env", "l", "m"], ["env", "l", "w"], ["env", "m", "v"], ["env", "v", "w"]):
        assert conflict in result.conflicts


@pytest.mark.parametrize(
    "obs, expected",
    [
        ("healthy", [[]]),
        ("mo_deadlock", [["MO"]]),
        ("can_deadlock", [["CAN"]]),
        ("laser_dead", [["LASER"]]),
        ("wm_dead", [["WM"]]),
        ("motion_only", [["CAN"], ["MO"]]),
    ],
)
@pytest.mark.parametrize("prover", ["ltur", "sat", "auto"])
def test_robot_architecture_model_of_figure_6_4(obs: str, expected: list[list[str]], prover: str) -> None:
    result = run("robot", obs, prover)
    assert result.diagnoses == expected
    assert result.consistent == (expected == [[]])
    assert result.engine == {"ltur": "hs-dag+ltur", "sat": "hs-dag+sat", "auto": "hs-dag+sat"}[prover]


def test_contract_json_shape_for_the_unobserved_can_case() -> None:
    result = run("robot", "motion_only")
    data = result.to_json()
    assert list(data) == [
        "model",
        "consistent",
        "diagnoses",
        "size",
        "groups",
        "conflicts",
        "complete",
        "engine",
        "stats",
    ]
    assert data["diagnoses"] == [["CAN"], ["MO"]]
    assert data["size"] == 2 and data["groups"] == [{"size": 2, "choices": [["CAN", "MO"]]}]
    assert data["conflicts"] == [["CAN", "MO"]]
    assert data["complete"] is True
    assert {"checks", "seconds", "compile_seconds"} <= set(data["stats"])
