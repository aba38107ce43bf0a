"""``mbd diagnose`` options: the prover, the node limit, and why there is no diagnosis."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mbd.cli.main import main

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize("prover", ["ltur", "sat", "auto"])
def test_the_prover_chosen_on_the_command_line_diagnoses_the_seed_robot(
    capsys: pytest.CaptureFixture[str], prover: str
) -> None:
    status, out, err = run(
        capsys,
        "diagnose",
        str(MODELS / "robot.xml"),
        str(MODELS / "obs" / "wm_dead.json"),
        "--prover",
        prover,
        "--format",
        "json",
    )
    data = json.loads(out)
    assert (status, err, data["diagnoses"]) == (1, "", [["WM"]])
    if prover != "auto":
        assert data["engine"] == f"hs-dag+{prover}"


def test_ltur_on_a_theory_that_is_not_horn_is_bad_usage(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    model = tmp_path / "or.xml"
    model.write_text('<model name="or"><component name="A" type="t"/><type name="t"><rule>a or b</rule></type></model>')
    obs = tmp_path / "obs.json"
    obs.write_text('{"observations": {"a": false}}')
    status, out, err = run(capsys, "diagnose", str(model), str(obs), "--prover", "ltur")
    assert status == 2 and out == "" and "Horn" in err and len(err.splitlines()) == 1


def test_a_node_limit_that_stops_the_search_is_exit_3_and_says_a_limit_was_hit(
    capsys: pytest.CaptureFixture[str],
) -> None:
    status, out, err = run(
        capsys, "diagnose", str(MODELS / "robot.xml"), str(MODELS / "obs" / "wm_dead.json"), "--max-nodes", "1"
    )
    assert status == 3 and err == ""
    assert "a limit" in out and "contradict" not in out


def test_observations_no_assumption_explains_are_exit_3_and_say_so(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    model = tmp_path / "fixed.xml"
    model.write_text(
        '<model name="fixed"><component name="A"><output connection="a"/></component><rule>ok(a)</rule></model>'
    )
    obs = tmp_path / "obs.json"
    obs.write_text('{"observations": {"correct(a)": false}}')
    status, out, err = run(capsys, "diagnose", str(model), str(obs))
    assert status == 3 and err == ""
    assert "contradict the model whatever is assumed faulty" in out


@pytest.mark.parametrize("value", ["0", "-1", "x"])
def test_a_node_limit_below_one_is_bad_usage(capsys: pytest.CaptureFixture[str], value: str) -> None:
    status, out, err = run(
        capsys, "diagnose", str(MODELS / "robot.xml"), str(MODELS / "obs" / "wm_dead.json"), "--max-nodes", value
    )
    assert status == 2 and out == "" and len(err.splitlines()) == 1
