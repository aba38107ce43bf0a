"""Two full stacks on one host, each with its own supervisor: a fault in one is the other's business not at all."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

from mbd.repair.local_process import popen_dying_with_parent, stop_process_group
from mbd.repair.stack import query_identity
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack, start_stack
from mbd.robot.transport import open_client

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

ACTING = {"diagnosis", "plan", "repair-started", "repair", "escalation", "action", "finding"}


def _acted(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What a supervisor did about its stack: diagnoses, plans, repairs; and any detection of a
    process count (what another stack's processes confused).  A detection of the drive's timing
    alone (a commanded drive whose wheels lag by a period on a loaded machine) passes without a
    diagnosis on a lone stack too."""
    return [
        e
        for e in events
        if e["kind"] in ACTING
        or (e["kind"] == "detection" and any(a.startswith("correct_processes") for a in e["observations"]))
    ]


def _events(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _wait(what: Callable[[], bool], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if what():
            return True
        time.sleep(0.2)
    return what()


@pytest.fixture
def two_stacks(tmp_path: Path) -> Iterator[tuple[Stack, Stack]]:
    first = start_stack(DEFAULT_MODEL, log_dir=tmp_path / "a")
    try:
        second = start_stack(DEFAULT_MODEL, log_dir=tmp_path / "b")
        try:
            yield first, second
        finally:
            second.stop()
    finally:
        first.stop()


def _supervise(stack: Stack, folder: Path) -> subprocess.Popen[bytes]:
    folder.mkdir(parents=True, exist_ok=True)
    argv = [
        sys.executable,
        "-m",
        "mbd",
        "supervise",
        str(DEFAULT_MODEL),
        "--connect",
        stack.endpoint,
        "--events",
        str(folder / "events.jsonl"),
        "--history",
        str(folder / "history.json"),
        "--format",
        "json",
    ]
    return popen_dying_with_parent(
        argv,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=open(folder / "stderr.txt", "wb"),
        start_new_session=True,
    )


@pytest.mark.timeout(900)
def test_a_fault_in_one_of_two_stacks_is_diagnosed_and_repaired_there_and_the_other_supervisor_does_nothing(
    two_stacks: tuple[Stack, Stack], tmp_path: Path
) -> None:
    faulty, quiet = two_stacks
    assert faulty.identity.stack_id != quiet.identity.stack_id
    assert faulty.can_port != quiet.can_port and faulty.endpoint != quiet.endpoint  # every port its own
    session = open_client(faulty.endpoint, role="operator")
    try:
        answered = query_identity(session)
        assert answered is not None and answered.stack_id == faulty.identity.stack_id and answered.pid > 0
        supervisors = {
            "faulty": _supervise(faulty, tmp_path / "faulty"),
            "quiet": _supervise(quiet, tmp_path / "quiet"),
        }
        try:
            logs = {name: tmp_path / name / "events.jsonl" for name in supervisors}
            for name, path in logs.items():
                assert _wait(lambda: any(e["kind"] == "started" for e in _events(path)), 120), (
                    tmp_path / name / "stderr.txt"
                ).read_text()[-2000:]
            started = {name: next(e for e in _events(path) if e["kind"] == "started") for name, path in logs.items()}
            assert started["faulty"]["stack"] == faulty.identity.stack_id
            assert started["quiet"]["stack"] == quiet.identity.stack_id
            time.sleep(15.0)  # both stacks healthy, side by side: neither supervisor acts
            for name, path in logs.items():
                acted = _acted(_events(path))
                assert acted == [], f"{name}: {acted[:3]}"
            inject("kill", "WM", session=session)
            assert _wait(lambda: any(e["kind"] == "recovered" for e in _events(logs["faulty"])), 180), [
                e["kind"] for e in _events(logs["faulty"])
            ]
            time.sleep(5.0)
        finally:
            for process in supervisors.values():
                stop_process_group(process, 10)
    finally:
        session.close()
    faulty_events = _events(logs["faulty"])
    diagnoses = [e["diagnoses"] for e in faulty_events if e["kind"] == "diagnosis"]
    assert diagnoses and all(d == [["WM"]] for d in diagnoses), diagnoses  # as if it were alone
    repairs = [e for e in faulty_events if e["kind"] == "repair"]
    assert [r["outcome"] for r in repairs] == ["repaired"] and repairs[0]["started"] == ["WM"]
    acted = _acted(_events(logs["quiet"]))
    assert acted == [], acted[:3]
    assert quiet.healthy() and faulty.healthy()
