"""``mbd validate`` checks ``<observer>`` declarations through the observer registry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mbd.cli.main import main

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


def _model(tmp_path: Path, observer: str) -> Path:
    path = tmp_path / "m.xml"
    path.write_text(
        '<model name="m">\n'
        '  <component name="WM" processes="1"><output connection="WorldState"/></component>\n'
        '  <connection name="WorldState" key="robot/wm/state"/>\n'
        f"  {observer}\n"
        '  <launch component="WM" command="python -m world.model"/>\n'
        "</model>\n"
    )
    return path


def _validate(capsys: pytest.CaptureFixture[str], path: Path) -> tuple[int, str, str]:
    status = main(["validate", str(path)])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.mark.parametrize(
    ("observer", "said"),
    [
        ('<observer kind="processes" componnet="WM"/>', "unknown attribute 'componnet'"),
        ('<observer kind="periodic" connection="WorldState" period-ms="fast"/>', "period-ms='fast' is not a number"),
        ('<observer kind="proceses" component="WM"/>', "no observer kind 'proceses'"),
        ('<observer component="WM"/>', "needs the attribute 'kind'"),
        ('<observer kind="processes" component="BE"/>', "names no component"),
        ('<observer kind="processes" component="WM" pattern="(unclosed"/>', "is not a regular expression"),
    ],
)
def test_a_bad_observer_declaration_is_one_line_naming_file_and_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, observer: str, said: str
) -> None:
    path = _model(tmp_path, observer)
    status, out, err = _validate(capsys, path)
    assert status == 2 and out == ""
    assert len(err.splitlines()) == 1
    assert err.startswith(f"{path}:4: ") and said in err


def test_good_observer_declarations_validate(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = _model(tmp_path, '<observer kind="processes" component="WM"/>')
    status, out, err = _validate(capsys, path)
    assert (status, err) == (0, "")
    assert re.search(r"valid - 1 components, .* 1 observers", out)


def test_the_shipped_robot_stack_validates(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = _validate(capsys, MODELS / "msl.xml")
    assert (status, err) == (0, "") and "27 observers" in out


def test_a_processes_observer_without_pattern_or_launch_says_what_it_needs(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "m.xml"
    path.write_text(
        '<model name="m">\n  <component name="A" processes="1"/>\n'
        '  <observer kind="processes" component="A"/>\n</model>\n'
    )
    status, out, err = _validate(capsys, path)
    assert status == 2 and out == "" and err.startswith(f"{path}:3: ")
    assert "needs pattern=" in err and "no <launch> for A" in err
