"""Isolation (seed Chapter 6: a failure of the diagnosis system must not hurt the control system):
the supervisor is a client of the stack's router; SIGKILLed in the middle of a repair it leaves
the stack running, and a new supervisor completes the repair from the history, once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.observers.session import free_endpoint
from mbd.repair.history import RepairHistory
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.transport import open_client
from mbd.supervision import EventKind, RepairStarted, read_events

from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start(timeout=90)
    try:
        yield running
    finally:
        running.stop()


def start_supervisor(stack: Stack, tmp_path: Path) -> subprocess.Popen[str]:
    env = dict(os.environ)  # the same state folder as the stack: its credentials
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(DEFAULT_MODEL),
            "--connect",
            stack.endpoint,
            "--observers",
            "robot-stack",
            "--events",
            str(tmp_path / "events.jsonl"),
            "--history",
            str(tmp_path / "history.json"),
            "--duration",
            "240",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )


def health(session: Any) -> dict[str, Any]:
    for reply in session.get("robot/supervisor/health", timeout=5.0):
        if reply.ok is not None:
            return dict(json.loads(reply.ok.payload.to_bytes()))
    return {}


@pytest.mark.timeout(300)
def test_sigkill_mid_repair_then_a_new_supervisor_completes_it_once(stack: Stack, tmp_path: Path) -> None:
    events = tmp_path / "events.jsonl"
    session = open_client(stack.endpoint, role="operator")
    control = ZenohProcessControl(session)
    first = start_supervisor(stack, tmp_path)
    second = None
    try:
        wait_for(lambda: health(session).get("healthy"), 90, "a healthy stack")
        inject("deadlock", "MO", session=session)
        wait_for(
            lambda: events.exists() and any(isinstance(e, RepairStarted) for e in read_events(events)),
            60,
            "the repair to start",
        )
        # both stopped (stop order BE, MO), BE not started again yet: the worst moment to die.
        # MO is "stopped" only for the few milliseconds between its stop and its start (the
        # history's writes), so "starting" (MO started again, not yet ready) counts too
        wait_for(lambda: control.status("MO").state in ("stopped", "starting"), 30, "MO stopped")
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        assert {s.component for s in control.statuses() if s.state == "running"} >= {"CAN", "LASER", "WM", "PL"}
        second = start_supervisor(stack, tmp_path)
        wait_for(lambda: health(session).get("healthy"), 120, "healthy again after the resumed repair")
        assert all(s.healthy for s in control.statuses())
        attempts = [e for e in RepairHistory(tmp_path / "history.json").entries if e.kind == "attempt"]
        assert len(attempts) == 1 and attempts[0].outcome == "completed"
        assert set(attempts[0].restart_set) == {"BE", "MO"}
        repairs = [e for e in read_events(events) if e.KIND is EventKind.REPAIR]
        assert [e.outcome for e in repairs] == ["completed"]  # type: ignore[attr-defined]
        assert stack.healthy()
    finally:
        for process in (first, second):
            if process is not None and process.poll() is None:
                process.send_signal(signal.SIGTERM)
                process.wait(timeout=60)
        session.close()
    assert second is not None and second.returncode == 0
