"""The robot's commands on bad input: one line on stderr and exit 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mbd.observers.session import free_endpoint, open_session
from mbd.repair.process_control import ProcessControl
from mbd.repair.zenoh_control import ZenohProcessControl

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(MBD + list(args), capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["robot", "--endpoint", "udp/127.0.0.1:7447", "--duration", "1"], "is not one of tcp/HOST:PORT"),
        (["robot", "--duration", "0"], "--duration must be positive"),
        (["robot", "--model", "/no/such/model.xml"], "/no/such/model.xml"),
    ],
)
def test_robot_commands_report_bad_input_in_one_line_and_exit_2(args: list[str], message: str) -> None:
    done = run(*[a.replace("{free}", free_endpoint()) for a in args])
    assert done.returncode == 2
    assert message in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


def test_inject_with_no_stack_listening_is_one_line_and_exit_4() -> None:
    done = run("inject", "kill", "MO", "--endpoint", free_endpoint())
    assert done.returncode == 4 and done.stdout == ""
    assert "no robot stack answers on" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


def test_remote_process_control_is_a_process_control() -> None:
    session = open_session()
    try:
        assert isinstance(ZenohProcessControl(session), ProcessControl)
    finally:
        session.close()
