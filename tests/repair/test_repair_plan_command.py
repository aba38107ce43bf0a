"""``mbd repair-plan`` on the seed's Figure 6.4 robot (sam_models/robot.xml) and its observation files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.cli.main import main
from mbd.repair import RepairHistory

SAM = Path(__file__).resolve().parents[2] / "sam_models"
ROBOT = SAM / "robot.xml"
OBS = SAM / "obs"


def plan_json(capsys, *args):
    status = main(["repair-plan", str(ROBOT), *args, "--format", "json"])
    out = capsys.readouterr()
    return status, json.loads(out.out), out.err


@pytest.mark.parametrize(
    "observations, diagnoses, chosen, stop_order, start_order",
    [
        ("mo_deadlock.json", [["MO"]], ["BE", "MO"], ["BE", "MO"], ["MO", "BE"]),
        ("laser_dead.json", [["LASER"]], ["BE", "GL", "LASER"], ["BE", "GL", "LASER"], ["LASER", "GL", "BE"]),
        ("wm_dead.json", [["WM"]], ["WM"], ["WM"], ["WM"]),
        (
            "can_deadlock.json",
            [["CAN"]],
            ["BE", "CAN", "KI", "MO", "SO"],
            ["SO", "BE", "MO", "KI", "CAN"],
            ["CAN", "KI", "MO", "BE", "SO"],
        ),
    ],
)
def test_seed_repair_examples_from_the_command_line(capsys, observations, diagnoses, chosen, stop_order, start_order):
    status, data, err = plan_json(capsys, str(OBS / observations))
    assert status == 1 and err == ""
    assert data == {
        "diagnoses": diagnoses,
        "candidates": [chosen],
        "chosen": chosen,
        "stop_order": stop_order,
        "start_order": start_order,
        "actions": [],
        "findings": [],
    }


def test_healthy_robot_needs_no_repair(capsys):
    status, data, _ = plan_json(capsys, str(OBS / "healthy.json"))
    assert status == 0
    assert data["diagnoses"] == [[]] and data["chosen"] == [] and data["start_order"] == []


def test_history_makes_the_plan_pass_over_a_tried_repair(capsys, tmp_path):
    history = tmp_path / "history.json"
    RepairHistory(history).record(["BE", "MO"], 3.0, "failed")
    status, data, _ = plan_json(capsys, str(OBS / "mo_deadlock.json"), "--history", str(history))
    assert status == 1
    assert data["candidates"] == [["BE", "MO"]]
    assert data["chosen"] == ["BE", "MO"]  # the only candidate was tried: the union of all is itself
    assert main(["repair-plan", str(ROBOT), str(OBS / "mo_deadlock.json"), "--history", str(history)]) == 1
    assert "every candidate was tried before" in capsys.readouterr().out


def test_text_output_names_the_orders(capsys):
    assert main(["repair-plan", str(ROBOT), str(OBS / "laser_dead.json")]) == 1
    out = capsys.readouterr().out
    assert "chosen: {BE, GL, LASER}" in out
    assert "stop order:  BE GL LASER" in out and "start order: LASER GL BE" in out


@pytest.mark.live
def test_a_broken_history_file_is_one_line_on_stderr_and_exit_2(tmp_path):
    history = tmp_path / "history.json"
    history.write_text("{broken")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mbd",
            "repair-plan",
            str(ROBOT),
            str(OBS / "mo_deadlock.json"),
            "--history",
            str(history),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{history}:1:") and "history is not JSON" in lines[0]


def test_a_dependency_cycle_is_exit_2_naming_it(tmp_path, capsys):
    model = tmp_path / "cycle.xml"
    model.write_text(
        '<model name="c" format="1">\n'
        '  <component name="A"><output connection="a"/></component>\n'
        '  <component name="B"><output connection="b"/></component>\n'
        '  <dependency component="A" on="B" strength="strong"/>\n'
        '  <dependency component="B" on="A" strength="weak"/>\n'
        "</model>\n"
    )
    obs = tmp_path / "obs.json"
    obs.write_text('{"observations": {"correct(a)": false}}')
    assert main(["repair-plan", str(model), str(obs)]) == 2
    err = capsys.readouterr().err
    assert "cycle" in err and str(model) in err and len(err.strip().splitlines()) == 1


def test_example_model_with_repair_policy_and_launch_descriptions_is_valid(capsys):
    assert main(["validate", str(SAM / "robot_repair.xml")]) == 0


MSL = SAM / "msl.xml"


@pytest.mark.parametrize(
    "observations, actions, findings",
    [
        (
            "encoder_hang.json",
            [{"component": "w", "action": "reset-encoders", "kind": "query", "key": "robot/motion/reset_encoders"}],
            [],
        ),
        ("motor_dead.json", [{"component": "m", "action": "safe-stop", "kind": "safe-stop"}], []),
        ("blocked_laser.json", [], [{"diagnosis": ["env"]}]),
    ],
)
def test_hardware_faults_plan_an_action_or_a_finding_never_a_restart(capsys, observations, actions, findings):
    status = main(["repair-plan", str(MSL), str(OBS / observations), "--format", "json"])
    data = json.loads(capsys.readouterr().out)
    assert status == 1
    assert data["actions"] == actions and data["findings"] == findings
    assert data["stop_order"] == [] and data["start_order"] == []
    main(["repair-plan", str(MSL), str(OBS / observations)])
    text = capsys.readouterr().out
    assert "restart w" not in text and "restart env" not in text and "start order" not in text
    assert ("finding: {env}" in text) == bool(findings)
    for action in actions:
        assert f"action: {action['action']} {action['component']}" in text


def test_stop_and_start_orders_name_only_launched_components(capsys, tmp_path):
    observations = tmp_path / "can.json"
    observations.write_text('{"observations": {"correct(CAN_1)": false}}')
    assert main(["repair-plan", str(MSL), str(observations), "--format", "json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["start_order"] == ["CAN", "KI", "MO", "BE", "SO"]
    from mbd import load_model
    from mbd.repair import parse_launch_specs

    launched = {s.component for s in parse_launch_specs(load_model(str(MSL)))}
    assert set(data["start_order"]) <= launched and set(data["stop_order"]) <= launched
