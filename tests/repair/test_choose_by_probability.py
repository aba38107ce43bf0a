"""``<repair><choose by="probability"/>``: the restart set most likely to repair the fault."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mbd.cli.main import main
from mbd.errors import RepairError
from mbd.models.reader import load_model
from mbd.repair.planner import plan_repair
from mbd.repair.policy import parse_policy

ROBOT = Path(__file__).resolve().parents[2] / "sam_models" / "robot.xml"


def _model(tmp_path: Path, choose: str | None) -> Path:
    path = tmp_path / "robot_choose.xml"
    inner = f'<repair><choose by="{choose}"/></repair>' if choose else ""
    path.write_text(f'<model name="robot" format="1"><include href="{ROBOT.name}"/>{inner}</model>')
    (tmp_path / ROBOT.name).write_text(ROBOT.read_text())
    return path


def test_by_probability_the_planner_picks_the_likelier_restart_set(tmp_path: Path) -> None:
    model = load_model(_model(tmp_path, "probability"))
    assert parse_policy(model).choose == "probability"
    diagnoses = [["CAN"], ["MO"]]
    seed = plan_repair(model, diagnoses)
    assert seed.chosen == ("BE", "CAN", "KI", "MO", "SO")  # the seed's: the largest set first
    likelier_mo = plan_repair(model, diagnoses, probabilities=[0.2, 0.7])
    assert likelier_mo.chosen == ("BE", "MO")
    likelier_can = plan_repair(model, diagnoses, probabilities=[0.7, 0.2])
    assert likelier_can.chosen == ("BE", "CAN", "KI", "MO", "SO")


def test_by_default_probabilities_change_nothing(tmp_path: Path) -> None:
    model = load_model(_model(tmp_path, None))
    assert parse_policy(model).choose == "seed"
    plan = plan_repair(model, [["CAN"], ["MO"]], probabilities=[0.2, 0.7])
    assert plan.chosen == ("BE", "CAN", "KI", "MO", "SO")


def test_an_unknown_choice_is_a_repair_error_at_its_line(tmp_path: Path) -> None:
    model = load_model(_model(tmp_path, "luck"))
    with pytest.raises(RepairError, match="choose"):
        parse_policy(model)


def test_repair_plan_learns_from_the_history_that_mo_was_the_culprit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _model(tmp_path, "probability")
    obs = tmp_path / "obs.json"
    obs.write_text(json.dumps({"observations": {"correct(MotionDelta)": False}}))
    # equal priors: a tie, the seed's order stands (the CAN set is the larger)
    main(["repair-plan", str(path), str(obs), "--format", "json"])
    assert json.loads(capsys.readouterr().out)["chosen"] == ["BE", "CAN", "KI", "MO", "SO"]
    history = tmp_path / "history.jsonl"
    from mbd.repair.history import RepairHistory

    h = RepairHistory(history)
    h.record(["MO"], 1.0, "repaired")
    h.mark_recovered(2.0)
    main(["repair-plan", str(path), str(obs), "--history", str(history), "--format", "json"])
    assert json.loads(capsys.readouterr().out)["chosen"] == ["BE", "MO"]
