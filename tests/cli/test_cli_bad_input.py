"""Bad input gets exit status 2, one line on stderr naming file and line, nothing on stdout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.cli.main import main

GOOD_MODEL = """<model name="m" format="1">
  <component name="A"><output connection="e"/></component>
  <component name="B"><output connection="f"><input connection="e"/></output></component>
</model>
"""
GOOD_OBS = {"observations": {"correct(f)": False}}


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def run_bad(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 2, (status, out, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


MODEL_CASES = {
    "malformed_xml": ("<model name='m'>\n  <component name='A'>\n</model>\n", ":3:", "malformed XML"),
    "doctype_with_entities": (
        '<?xml version="1.0"?>\n<!DOCTYPE model [<!ENTITY x "boom">]>\n<model name="m">&x;</model>\n',
        ":2:",
        "DOCTYPE",
    ),
    "dependency_cycle": (
        GOOD_MODEL.replace(
            "</model>", '<dependency component="A" on="B"/>\n<dependency component="B" on="A"/>\n</model>'
        ),
        ":4:",
        "cycle",
    ),
    "unknown_component": (GOOD_MODEL.replace("</model>", '<dependency component="A" on="Z"/>\n</model>'), ":4:", "'Z'"),
    "unknown_type": (GOOD_MODEL.replace("</model>", '<component name="m1" type="motr"/>\n</model>'), ":4:", "'motr'"),
    "rule_syntax_error": (GOOD_MODEL.replace("</model>", "<rule>a and (b or</rule>\n</model>"), ":4:", "rule"),
    "include_outside_folder": (GOOD_MODEL.replace("</model>", '<include href="../x.xml"/>\n</model>'), ":4:", "leaves"),
    "include_url": (
        GOOD_MODEL.replace("</model>", '<include href="http://example.org/x.xml"/>\n</model>'),
        ":4:",
        "URL",
    ),
    "wrong_root": ("<models/>\n", ":1:", "root"),
    "unknown_element": (GOOD_MODEL.replace("</model>", "<componnet name='x'/>\n</model>"), ":4:", "componnet"),
    "duplicate_component": (GOOD_MODEL.replace("</model>", "<component name='A'/>\n</model>"), ":4:", "twice"),
    "bad_processes": (GOOD_MODEL.replace('name="A"', 'name="A" processes="two"'), ":2:", "processes"),
}


@pytest.mark.parametrize("case", sorted(MODEL_CASES))
def test_bad_model_file_is_one_line_and_exit_2(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text, where, what = MODEL_CASES[case]
    model = write(tmp_path / "models", "model.xml", text)
    obs = write(tmp_path, "obs.json", json.dumps(GOOD_OBS))
    for argv in (("diagnose", str(model), str(obs)), ("validate", str(model)), ("compile", str(model))):
        line = run_bad(capsys, *argv)
        assert line.startswith(str(model) + where), line
        assert what in line, line


OBS_CASES = {
    "not_json": ('{"observations": {"correct(f)": fals}}', ":1:", "not valid JSON"),
    "unknown_atom": ('{"observations": {\n "correct(g)": false}}', ":2:", "unknown atom"),
    "string_value": ('{"observations": {"correct(f)": "no"}}', ":1:", "true or false"),
    "number_for_boolean": ('{"observations": {"correct(f)": 0}}', ":1:", "true or false"),
    "not_an_object": ("[1, 2]", ":1:", "observations"),
    "diagnosis_atom": ('{"observations": {"AB(A)": true}}', ":1:", "diagnosis atom"),
}


@pytest.mark.parametrize("case", sorted(OBS_CASES))
def test_bad_observation_file_is_one_line_and_exit_2(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, where, what = OBS_CASES[case]
    model = write(tmp_path, "model.xml", GOOD_MODEL)
    obs = write(tmp_path, "obs.json", text)
    line = run_bad(capsys, "diagnose", str(model), str(obs))
    assert line.startswith(str(obs) + where), line
    assert what in line, line


def test_missing_files_are_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = write(tmp_path, "model.xml", GOOD_MODEL)
    assert "file not found" in run_bad(capsys, "diagnose", str(tmp_path / "none.xml"), "x.json")
    line = run_bad(capsys, "diagnose", str(model), str(tmp_path / "none.json"))
    assert line.startswith(str(tmp_path / "none.json")) and "not found" in line


def test_value_port_needs_a_number(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = write(
        tmp_path, "m.xml", '<model name="p"><component name="A1" type="adder" in1="a" in2="b" out="c"/></model>'
    )
    obs = write(tmp_path, "o.json", '{"observations": {"a": true}}')
    assert "needs a number" in run_bad(capsys, "diagnose", str(model), str(obs))


def test_bad_usage_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert "--max-card" in run_bad(capsys, "diagnose", "m.xml", "o.json", "--max-card", "-1")
    assert "invalid choice" in run_bad(capsys, "diagnose", "m.xml", "o.json", "--engine", "magic")


@pytest.mark.live
def test_exit_statuses_through_the_installed_command(tmp_path: Path) -> None:
    model = write(tmp_path, "model.xml", GOOD_MODEL)
    fault = write(tmp_path, "fault.json", json.dumps(GOOD_OBS))
    fine = write(tmp_path, "fine.json", '{"observations": {"correct(f)": true}}')
    broken = write(tmp_path, "broken.xml", "<model")
    command = [sys.executable, "-m", "mbd", "diagnose", str(model)]
    done = subprocess.run([*command, str(fault), "--format", "json"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert json.loads(done.stdout)["diagnoses"] == [["A"], ["B"]]
    assert subprocess.run([*command, str(fine)], capture_output=True, timeout=60).returncode == 0
    bad = subprocess.run(
        [sys.executable, "-m", "mbd", "diagnose", str(broken), str(fine)], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1


def test_inconsistent_observations_without_diagnosis_exit_3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = write(
        tmp_path,
        "m.xml",
        '<model name="c"><rule>a implies b</rule><component name="X" type="buf" inputs="i" output="o"/></model>',
    )
    obs = write(tmp_path, "o.json", '{"observations": {"a": true, "b": false}}')
    assert main(["diagnose", str(model), str(obs)]) == 3
    assert "no diagnosis" in capsys.readouterr().out
