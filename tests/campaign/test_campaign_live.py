"""``mbd campaign`` end to end on real stacks: its own, and a running stack it attaches to.

Each figure of the report is checked against the files it was computed from: the
supervisor's event log and history, read here again."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

from mbd.events import Repair, RepairStarted, Started, read_events
from mbd.models.reader import load_model
from mbd.observers.session import free_endpoint
from mbd.repair.history import RepairHistory
from mbd.repair.launch import parse_launch_specs
from mbd.robot.campaign.checks import strong_closure
from mbd.robot.campaign.cli import hardware_targets
from mbd.robot.campaign.draw import draw_schedule
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MODEL = load_model(DEFAULT_MODEL)


def campaign(*args: str, timeout: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mbd", "campaign", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def check_against_the_files(
    report: dict[str, Any], events_path: Path, history_path: Path, kinds: str, faults: int, seed: int
) -> None:
    schedule = draw_schedule(
        faults,
        seed,
        kinds.split(","),
        [s.component for s in parse_launch_specs(MODEL)],
        hardware_targets(MODEL),
        strong_closure(MODEL),
    )
    assert [(r["kind"], r["target"]) for r in report["rows"]] == [
        (f.kind, f.target) for e in schedule for f in e.faults
    ]
    events = read_events(events_path)
    history = RepairHistory(history_path).entries
    attempts = {e.attempt for e in events if isinstance(e, (RepairStarted, Repair)) and e.attempt}
    assert attempts and attempts <= {h.attempt for h in history if h.kind == "attempt"}
    kills = [r for r in report["rows"] if r["kind"] == "supervisor"]
    assert kills and all(r["recovered"] and r["seconds"] > 0 for r in kills)
    assert len({e.pid for e in events if isinstance(e, Started)}) == 1 + len(kills)


@pytest.mark.timeout(300)
def test_a_small_campaign_on_its_own_stack_recovers_every_fault_including_a_supervisor_sigkill(tmp_path: Path) -> None:
    report_path, events, history = tmp_path / "c.json", tmp_path / "events.jsonl", tmp_path / "history.jsonl"
    kinds = "kill,deadlock,supervisor"
    started = time.monotonic()
    done = campaign(
        "--faults",
        "4",
        "--seed",
        "7",
        "--kinds",
        kinds,
        "--report",
        str(report_path),
        "--events",
        str(events),
        "--history",
        str(history),
        "--fault-timeout",
        "60",
        timeout=280,
    )
    took = time.monotonic() - started
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    report = json.loads(report_path.read_text())
    assert (report["faults"], report["recovered"]) == (4, 4)
    assert (report["wrong_restarts"], report["overlapping_repairs"], report["lost_history"]) == (0, 0, 0)
    assert [r["mode"] for r in report["rows"]].count("supervisor-mid-repair") == 2  # its fault and the SIGKILL
    mid = [r for r in report["rows"] if r["mode"] == "supervisor-mid-repair"]
    assert mid[0]["recovered"] and mid[0]["target"] in mid[0]["restarted"]
    assert any(isinstance(e, Repair) and e.outcome == "completed" for e in read_events(events)) or any(
        "had ended" in n for n in mid[0]["notes"]
    )  # the new supervisor completed the repair it found begun
    check_against_the_files(report, events, history, kinds, 4, 7)
    assert report["median_seconds"] is not None and report["p95_seconds"] >= report["median_seconds"]
    assert "faults 4, recovered 4" in done.stdout.replace("\n", " ")
    print(f"campaign of 4 faults: {took:.1f} s")


@pytest.mark.timeout(300)
def test_a_campaign_attaches_to_a_running_stack_and_supervisor_and_replaces_the_supervisor_it_kills(
    tmp_path: Path,
) -> None:
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    stack.start(timeout=150)
    events, history, report_path = tmp_path / "events.jsonl", tmp_path / "history.jsonl", tmp_path / "c.json"
    supervisor = subprocess.Popen(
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
            str(events),
            "--history",
            str(history),
            "--format",
            "json",
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    pids = {supervisor.pid}
    try:
        end = time.monotonic() + 60
        while not (events.exists() and any(isinstance(e, Started) for e in read_events(events))):
            assert time.monotonic() < end and supervisor.poll() is None, "the supervisor did not start"
            time.sleep(0.2)
        kinds = "kill,supervisor"
        done = campaign(
            "--connect",
            stack.endpoint,
            "--events",
            str(events),
            "--history",
            str(history),
            "--faults",
            "2",
            "--seed",
            "3",
            "--kinds",
            kinds,
            "--report",
            str(report_path),
            "--fault-timeout",
            "60",
            timeout=250,
        )
        pids |= {e.pid for e in read_events(events) if isinstance(e, Started)}
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
        report = json.loads(report_path.read_text())
        assert (
            report["faults"],
            report["recovered"],
            report["wrong_restarts"],
            report["overlapping_repairs"],
            report["lost_history"],
        ) == (2, 2, 0, 0, 0)
        assert report["settings"]["stack"] == stack.endpoint
        check_against_the_files(report, events, history, kinds, 2, 3)
        newest = [e.pid for e in read_events(events) if isinstance(e, Started)][-1]
        assert newest != supervisor.pid and psutil.pid_exists(newest)  # the user's new supervisor runs on
    finally:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for pid in pids:
            try:
                psutil.Process(pid).wait(timeout=30)
            except psutil.NoSuchProcess:
                pass
            except psutil.TimeoutExpired:
                os.kill(pid, signal.SIGKILL)
        supervisor.poll()
        stack.stop()
