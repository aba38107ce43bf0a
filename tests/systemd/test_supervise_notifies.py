"""``mbd supervise`` and ``mbd robot`` as ``Type=notify`` services: READY=1, STATUS, WATCHDOG=1
at half of WATCHDOG_USEC and STOPPING=1, and no launched process inherits NOTIFY_SOCKET."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest

from mbd.observers.session import free_endpoint

from .listener import NotifySocket

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

REPO = Path(__file__).resolve().parents[2]
PIPELINE = REPO / "sam_models" / "user_stack" / "pipeline.xml"


def _service_env(listener: NotifySocket, tmp_path: Path, watchdog_s: float) -> dict[str, str]:
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "NOTIFY_SOCKET": listener.path,
        "WATCHDOG_USEC": str(int(watchdog_s * 1e6)),
    }
    env.pop("WATCHDOG_PID", None)
    return env


def _stop(process: subprocess.Popen[str]) -> tuple[str, str]:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
    try:
        return process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        return process.communicate()


@pytest.mark.timeout(180)
def test_supervise_is_ready_once_every_observer_reported_and_pings_from_its_loop(tmp_path: Path) -> None:
    listener = NotifySocket(tmp_path)
    supervisor = subprocess.Popen(
        [sys.executable, "-m", "mbd", "supervise", str(PIPELINE), "--launch", "--duration", "120"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=_service_env(listener, tmp_path, 2.0),
    )
    try:
        ready = listener.wait_for("READY", "1", timeout=90)
        statuses = listener.values("STATUS")
        assert statuses[0].startswith("starting")
        assert any(s.startswith("monitoring") for s in statuses)
        for child in psutil.Process(supervisor.pid).children(recursive=True):
            assert "NOTIFY_SOCKET" not in child.environ()  # a launched program never speaks for the daemon
        listener.wait_for("WATCHDOG", "1", timeout=10)
        pings: list[float] = []
        while len(pings) < 4:
            pings = [t for t in listener.times("WATCHDOG") if t > ready]
        gaps = [b - a for a, b in zip(pings, pings[1:])]
        assert all(0.5 < gap < 1.9 for gap in gaps), gaps  # about half of WatchdogSec=2, well inside it
    finally:
        out, err = _stop(supervisor)
    assert supervisor.returncode == 0, err
    assert listener.values("STOPPING") == ["1"]
    listener.close()


@pytest.mark.timeout(240)
def test_robot_is_ready_once_every_service_is_up_and_says_it_stops(tmp_path: Path) -> None:
    listener = NotifySocket(tmp_path)
    robot = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "robot",
            "--endpoint",
            free_endpoint(),
            "--duration",
            "150",
            "--start-timeout",
            "120",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=_service_env(listener, tmp_path, 4.0),
    )
    try:
        listener.wait_for("READY", "1", timeout=150)
        assert listener.values("STATUS")[-1].startswith("running ")
        for child in psutil.Process(robot.pid).children(recursive=True):
            try:
                assert "NOTIFY_SOCKET" not in child.environ()
            except psutil.NoSuchProcess:
                continue
        ready = listener.wait_for("READY", "1")
        while len([t for t in listener.times("WATCHDOG") if t > ready]) < 2:
            pass
    finally:
        out, err = _stop(robot)
    assert robot.returncode == 0, err
    assert listener.values("STOPPING") == ["1"]
    listener.close()
