"""``mbd supervise``: bad options and an unreadable model are one line and exit 2; a stack that
does not answer is one line and exit 4 (StackUnavailableError)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.cli.supervise import default_history
from mbd.observers.session import free_endpoint

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MSL = Path(__file__).resolve().parents[2] / "sam_models" / "msl.xml"


def supervise(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mbd", "supervise", *args], capture_output=True, text=True, timeout=120, env=env
    )


@pytest.mark.parametrize(
    "args, word",
    [
        (["--stable", "soon"], "--stable"),
        (["--stable", "-1"], "--stable"),
        (["--duration", "0"], "--duration"),
        (["--format", "xml"], "--format"),
        (["--observers", "nothing-like-it"], "nothing-like-it"),
        (["--events", "/no/such/folder/e.jsonl"], "/no/such/folder"),
        (["--connect", "tcp/10.1.2.3:7447"], "loopback"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(args: list[str], word: str) -> None:
    done = supervise(str(MSL), *args)
    assert done.returncode == 2, done.stderr
    assert done.stdout == "" and len(done.stderr.strip().splitlines()) == 1 and word in done.stderr


def test_an_unreadable_model_names_the_file(tmp_path: Path) -> None:
    broken = tmp_path / "broken.xml"
    broken.write_text("<model name='x' format='1'><component name='A'></model>")
    done = supervise(str(broken))
    assert done.returncode == 2 and str(broken) in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_a_stack_that_does_not_answer_is_exit_4(tmp_path: Path) -> None:
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path)}
    done = supervise(str(MSL), "--connect", free_endpoint(), env=env)
    assert done.returncode == 4, done.stderr
    assert done.stdout == "" and len(done.stderr.strip().splitlines()) == 1 and "no stack answers" in done.stderr


def test_launch_needs_launch_elements(tmp_path: Path) -> None:
    model = tmp_path / "m.xml"
    model.write_text("<model name='m' format='1'><component name='A' processes='1'/></model>")
    done = supervise(str(model), "--launch")
    assert done.returncode == 2 and "<launch>" in done.stderr


def test_the_default_history_is_under_xdg_state_home(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    assert default_history("msl-robot") == tmp_path / "mbd" / "msl-robot-history.json"
