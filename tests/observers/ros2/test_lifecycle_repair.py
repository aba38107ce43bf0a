"""A managed node that stops publishing is repaired through its lifecycle services."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mbd.observers.ros2.lifecycle import change_state, get_state, restart_managed
from mbd.observers.ros2.participant import Participant
from mbd.observers.ros2.session import open_ros2_session
from mbd.supervision import EventKind, read_events
from tests.observers.ros2.ros2_helpers import REPO, Robot, wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def _mbd(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=60, env=env)


def test_restart_managed_walks_a_node_back_to_active_from_any_state(robot: Robot) -> None:
    robot.node("laser", "--lifecycle")
    session = open_ros2_session([robot.endpoint])
    participant = Participant(session, "/tester")
    try:
        assert wait_for(lambda: _state(participant) == "unconfigured", 10)
        assert restart_managed(participant, "/laser") == ["configure", "activate"]
        assert get_state(participant, "/laser") == "active"
        assert restart_managed(participant, "/laser") == ["deactivate", "cleanup", "configure", "activate"]
        change_state(participant, "/laser", "deactivate")
        assert restart_managed(participant, "/laser") == ["cleanup", "configure", "activate"]
    finally:
        participant.close()
        session.close()
    state = _mbd("ros2", "lifecycle", "/laser", "state", "--connect", robot.endpoint)
    assert (state.returncode, state.stdout) == (0, "active\n"), state.stderr
    nobody = _mbd("ros2", "lifecycle", "/nobody", "state", "--connect", robot.endpoint, "--timeout", "0.5")
    assert nobody.returncode == 1 and "did not answer" in nobody.stderr


def _state(participant: Participant) -> str | None:
    try:
        return get_state(participant, "/laser", 0.5)
    except Exception:
        return None


@pytest.mark.timeout(300)
def test_a_deactivated_managed_laser_is_diagnosed_and_brought_back_through_its_lifecycle(
    robot: Robot, tmp_path: Path
) -> None:
    robot.node("laser", "--lifecycle")
    session = open_ros2_session([robot.endpoint])
    participant = Participant(session, "/tester")
    events = tmp_path / "events.jsonl"
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "MBD_ROS2_ROUTER": robot.endpoint,
        "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
    }
    supervisor = None
    try:
        assert wait_for(lambda: _state(participant) == "unconfigured", 10)
        restart_managed(participant, "/laser")
        supervisor = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mbd",
                "supervise",
                str(REPO / "examples" / "ros2" / "managed.xml"),
                "--launch",
                "--connect",
                robot.endpoint,
                "--security",
                "none",
                "--events",
                str(events),
                "--history",
                str(tmp_path / "history.json"),
                "--duration",
                "250",
            ],
            env=env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )

        def healthy() -> bool:
            return events.exists() and any(
                e.KIND is EventKind.OBSERVATION and e.atom == "correct(cmd_vel)" and e.value is True  # type: ignore[attr-defined]
                for e in read_events(events)
            )

        assert wait_for(healthy, 60)
        time.sleep(1.0)
        change_state(participant, "/laser", "deactivate")  # alive, publishes nothing
        assert wait_for(lambda: any(e.KIND is EventKind.RECOVERED for e in read_events(events)), 150)
        found = read_events(events)
        diagnosis = next(e for e in found if e.KIND is EventKind.DIAGNOSIS)
        assert [list(d) for d in diagnosis.diagnoses] == [["laser"]]  # type: ignore[attr-defined]
        action = [e for e in found if e.KIND is EventKind.ACTION][-1]  # a loaded machine may need two
        assert (action.component, action.action, action.outcome) == ("laser", "lifecycle-restart", "done")  # type: ignore[attr-defined]
        assert "active again: cleanup, configure, activate" in action.detail  # type: ignore[attr-defined]
        assert get_state(participant, "/laser") == "active"
    finally:
        if supervisor is not None:
            supervisor.send_signal(signal.SIGTERM)
            supervisor.communicate(timeout=60)
        participant.close()
        session.close()
