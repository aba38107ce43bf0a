"""The commands on good input: diagnose, compile, validate, limits."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mbd
from mbd.cli.main import main
from mbd.models.generate import layered_sam, simulate_faults

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert err == ""
    return status, out


def test_consistent_observations_give_the_empty_diagnosis(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run(
        capsys, "diagnose", str(MODELS / "robot.xml"), str(MODELS / "obs" / "healthy.json"), "--format", "json"
    )
    data = json.loads(out)
    assert status == 0 and data["consistent"] is True and data["diagnoses"] == [[]] and data["conflicts"] == []


def test_text_output_names_the_diagnoses(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run(capsys, "diagnose", str(MODELS / "drive_laser.xml"), str(MODELS / "obs" / "blocked_laser.json"))
    assert status == 1
    assert "{env}" in out and "fault diagnosed" in out


def test_max_card_bounds_the_all_minimal_search(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run(
        capsys,
        "diagnose",
        str(MODELS / "polybox.xml"),
        str(MODELS / "obs" / "polybox.json"),
        "--all",
        "--max-card",
        "1",
        "--format",
        "json",
    )
    data = json.loads(out)
    assert data["diagnoses"] == [["A1"], ["M1"]]
    assert data["complete"] is False  # the double faults lie beyond the bound


def test_a_timeout_returns_what_was_found_with_complete_false(tmp_path: Path) -> None:
    model = layered_sam(1000, seed=1)
    faulty = {"C100", "C500", "C900"}
    diagnoser = mbd.Diagnoser(model)
    result = diagnoser.diagnose(simulate_faults(model, faulty, observe=0.5, seed=1), timeout=1e-9)
    assert result.complete is False
    assert result.exit_status in (1, 3)


def test_compile_formats(capsys: pytest.CaptureFixture[str]) -> None:
    model = str(MODELS / "drive_vision.xml")
    _, text = run(capsys, "compile", model)
    assert "not AB(m) and drive_command(m) implies motor_on(m)" in text
    _, dimacs = run(capsys, "compile", model, "--format", "dimacs")
    header = next(line for line in dimacs.splitlines() if line.startswith("p cnf"))
    _, atoms, clauses = header.split()[1:]
    assert int(clauses) == sum(1 for line in dimacs.splitlines() if line.endswith(" 0"))
    _, as_json = run(capsys, "compile", model, "--format", "json")
    data = json.loads(as_json)
    assert data["horn"] is True and set(data["components"]) == {"m", "w", "v", "env"}
    assert len(data["atoms"]) == int(atoms)


def test_validate_reports_the_model_summary(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run(capsys, "validate", str(MODELS / "msl.xml"))
    assert status == 0 and "valid" in out and "observers" in out


def test_includes_resolve_relative_to_the_including_file(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "parts.xml").write_text(
        '<model name="parts"><type name="lamp"><rule>on(self) iff lit(self)</rule></type></model>'
    )
    (tmp_path / "m.xml").write_text(
        '<model name="m"><include href="lib/parts.xml"/><component name="L1" type="lamp"/></model>'
    )
    result = mbd.diagnose(mbd.load_model(tmp_path / "m.xml"), {"on(L1)": True, "lit(L1)": False})
    assert result.diagnoses == [["L1"]]
