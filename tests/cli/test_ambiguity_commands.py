"""``mbd diagnose --rank/--next``, ``mbd analyze`` and ``mbd validate``'s diagnosability warning."""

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


def test_rank_orders_the_blocked_robot_diagnoses_most_probable_first(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys,
        "diagnose",
        str(MODELS / "msl.xml"),
        str(MODELS / "obs" / "blocked_vision.json"),
        "--rank",
        "--format",
        "json",
    )
    data = json.loads(out)
    assert status == 1
    # the environment's prior (0.02, hardware.xml) is four times the vision system's (0.005)
    assert data["diagnoses"] == [["env"], ["v"]]
    assert len(data["probabilities"]) == 2 and data["probabilities"][0] > data["probabilities"][1]
    assert data["probabilities"][0] / data["probabilities"][1] == pytest.approx(
        (0.02 / 0.98) / (0.005 / 0.995), rel=1e-3
    )
    assert data["coverage"]["coverage"] == pytest.approx(sum(data["probabilities"]), rel=1e-4)


def test_next_names_the_observation_that_separates_can_from_mo(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys,
        "diagnose",
        str(MODELS / "robot.xml"),
        str(MODELS / "obs" / "motion_only.json"),
        "--next",
        "--format",
        "json",
    )
    data = json.loads(out)
    observed = json.loads((MODELS / "obs" / "motion_only.json").read_text())["observations"]
    assert status == 1 and data["diagnoses"] == [["CAN"], ["MO"]]
    assert data["next"][0] == {"atom": "correct(CAN_1)", "expected_entropy": 0.0, "p_true": 0.5}
    assert not {c["atom"] for c in data["next"]} & set(observed)
    entropies = [c["expected_entropy"] for c in data["next"]]
    assert entropies == sorted(entropies)


def test_next_in_text_prints_the_expected_entropies(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys, "diagnose", str(MODELS / "robot.xml"), str(MODELS / "obs" / "motion_only.json"), "--next"
    )
    assert status == 1 and "{CAN}  p = 0.4" in out and "correct(CAN_1)  0.0000" in out


def test_analyze_msl_with_pairs_finds_the_blocked_robot_class(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "analyze", str(MODELS / "msl.xml"), "--faults", "2", "--format", "json")
    data = json.loads(out)
    assert status == 0
    assert len(data["faults"]) == 16 + 16 * 15 // 2
    by_fault = {tuple(f["fault"]): f for f in data["faults"]}
    assert by_fault[("env",)]["indistinguishable_from"] == [["env", "l"], ["env", "v"], ["l", "v"]]
    assert all(f["detectable"] for f in data["faults"])
    assert data["suggestions"][0] == {"observe": "movement", "splits": 2}
    assert "drive_command(m)" in data["observable"]


def test_analyze_text_lists_classes_and_suggestions(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "analyze", str(MODELS / "msl.xml"), "--faults", "2")
    assert status == 0 and "indistinguishable: {env} {env, l} {env, v} {l, v}" in out
    assert "observe movement: splits 2" in out


def test_analyze_rejects_three_faults(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "analyze", str(MODELS / "msl.xml"), "--faults", "3")
    assert status == 2 and out == "" and len(err.splitlines()) == 1


def test_validate_warns_about_a_component_that_is_never_diagnosed_alone(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    model = tmp_path / "twins.xml"
    model.write_text(
        '<model name="twins">'
        '<component name="A" processes="1"><output connection="a"/></component>'
        '<component name="B" processes="1"><output connection="b"><input connection="a"/></output></component>'
        '<component name="H" processes="1"><output connection="h"/></component>'
        '<connection name="b" key="t/b"/>'
        '<observer kind="periodic" connection="b" period-ms="100"/>'
        "</model>"
    )
    status, out, err = run(capsys, "validate", str(model))
    assert status == 0 and "valid" in out
    lines = err.splitlines()
    assert any("component A can never be diagnosed alone" in x and "B" in x for x in lines)
    assert any("component H can never be diagnosed alone: no observation" in x for x in lines)


@pytest.mark.parametrize("prior", ["0", "1", "1.5", "-0.1", "often"])
def test_a_prior_outside_zero_and_one_is_a_model_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, prior: str
) -> None:
    model = tmp_path / "bad.xml"
    model.write_text(f'<model name="bad">\n<component name="A" processes="1" prior="{prior}"/>\n</model>')
    status, out, err = run(capsys, "validate", str(model))
    assert status == 2 and out == ""
    assert len(err.splitlines()) == 1 and "prior" in err and "bad.xml" in err and ":2" in err


def test_analyze_a_circuit_at_its_ports(capsys: pytest.CaptureFixture[str]) -> None:
    c17 = Path(__file__).resolve().parents[2] / "benchmarks" / "iscas85" / "c17.bench.xz"
    status, out, _ = run(capsys, "analyze", str(c17), "--faults", "2", "--format", "json")
    data = json.loads(out)
    assert status == 0 and len(data["observable"]) == 7  # five inputs, two outputs
    by_fault = {tuple(f["fault"]): f for f in data["faults"]}
    assert by_fault[("G22gat",)]["indistinguishable_from"] == [["G10gat", "G22gat"]]


def test_analyze_refuses_value_components_naming_the_file(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "analyze", str(MODELS / "polybox.xml"))
    assert status == 2 and out == "" and "polybox.xml" in err and len(err.splitlines()) == 1
