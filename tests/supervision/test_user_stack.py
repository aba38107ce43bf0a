"""A user's own stack of plain programs, supervised with ``mbd supervise --launch``: killing one
restarts the restart set the diagnosis and the dependencies give (seed Sections 6.4-6.5)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from mbd.supervision import EventKind, Repair, RepairStarted, read_events

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

PIPELINE = Path(__file__).resolve().parents[2] / "sam_models" / "user_stack" / "pipeline.xml"


def children(pid: int) -> dict[str, int]:
    """The supervisor's launched programs by script name."""
    found: dict[str, int] = {}
    for child in psutil.Process(pid).children(recursive=True):
        try:
            line = " ".join(child.cmdline())
        except psutil.Error:
            continue
        for name in ("sensor.py", "filter.py", "logger.sh"):
            if line.endswith(name) and child.status() != psutil.STATUS_ZOMBIE:
                found[name] = child.pid
    return found


def wait_for(check, seconds: float):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = check()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError("timed out")


@pytest.mark.timeout(150)
def test_killing_the_sensor_restarts_sensor_and_filter_not_the_logger(tmp_path: Path) -> None:
    events = tmp_path / "events.jsonl"
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    supervisor = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(PIPELINE),
            "--launch",
            "--events",
            str(events),
            "--duration",
            "120",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        wait_for(lambda: events.exists() and any(e.KIND is EventKind.STARTED for e in read_events(events)), 60)
        before = wait_for(lambda: (lambda c: c if len(c) == 3 else None)(children(supervisor.pid)), 30)
        os.kill(before["sensor.py"], signal.SIGKILL)
        repair = wait_for(lambda: [e for e in read_events(events) if isinstance(e, Repair)], 60)[0]
        assert repair.outcome == "repaired"
        started = next(e for e in read_events(events) if isinstance(e, RepairStarted))
        assert tuple(started.stop_order) == ("filter", "sensor")
        assert tuple(started.start_order) == ("sensor", "filter")
        diagnosis = next(e for e in read_events(events) if e.KIND is EventKind.DIAGNOSIS)
        assert [list(d) for d in diagnosis.diagnoses] == [["sensor"]]  # type: ignore[attr-defined]
        after = wait_for(lambda: (lambda c: c if len(c) == 3 else None)(children(supervisor.pid)), 30)
        assert after["logger.sh"] == before["logger.sh"]  # weakly coupled: left running
        assert after["sensor.py"] != before["sensor.py"] and after["filter.py"] != before["filter.py"]
        wait_for(lambda: any(e.KIND is EventKind.RECOVERED for e in read_events(events)), 30)
    finally:
        supervisor.send_signal(signal.SIGTERM)
        out, err = supervisor.communicate(timeout=60)
    assert supervisor.returncode == 0, err
    stopped = [e for e in read_events(events) if e.KIND is EventKind.STOPPED]
    assert stopped and stopped[-1].repair == "none"  # type: ignore[attr-defined]
    assert "repair repaired: stopped filter sensor, started sensor filter" in out
    for pid in after.values():
        assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
