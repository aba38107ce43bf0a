"""``mbd supervise`` with its event log and history on a full disk (a real tmpfs, filled) still
repairs: events go on in memory and over Zenoh, the history in memory, each said once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import pytest
import zenoh

from mbd.observers.session import free_endpoint
from mbd.robot.faults import inject
from mbd.robot.keys import SUPERVISOR_EVENTS
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.transport import open_client

from .supervise_process import start_supervise
from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def full_disk(tmp_path: Path) -> Iterator[Path]:
    folder = tmp_path / "full"
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True, text=True
    )
    assert mounted.returncode == 0, f"cannot mount a tmpfs (util-linux mount, as root): {mounted.stderr}"
    try:
        fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT, 0o600)
        try:
            while os.write(fd, b"\0" * 512):
                pass
        except OSError:  # full
            pass
        finally:
            os.close(fd)
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start(timeout=90)
    try:
        yield running
    finally:
        running.stop()


def health(session: Any) -> dict[str, Any]:
    for reply in session.get("robot/supervisor/health", timeout=5.0):
        if reply.ok is not None:
            return dict(json.loads(reply.ok.payload.to_bytes()))
    return {}


@pytest.mark.timeout(300)
def test_a_full_disk_under_events_and_history_still_repairs_a_deadlock(stack: Stack, full_disk: Path) -> None:
    session = open_client(stack.endpoint, role="operator")
    seen: list[dict[str, Any]] = []
    lock = threading.Lock()

    def on_event(sample: zenoh.Sample) -> None:
        with lock:
            seen.append(json.loads(sample.payload.to_bytes()))

    subscriber = session.declare_subscriber(SUPERVISOR_EVENTS, on_event)
    supervisor = start_supervise(stack.endpoint, full_disk / "events.jsonl", full_disk / "history.json")
    try:
        answer = wait_for(lambda: (lambda h: h if h.get("healthy") else None)(health(session)), 120, "a healthy stack")
        assert "events.jsonl" in answer["events_dropped"]  # said in the health answer
        injected = time.monotonic()
        inject("deadlock", "MO", session=session)

        def kinds() -> list[str]:
            with lock:
                return [e["kind"] for e in seen]

        wait_for(lambda: "recovered" in kinds(), 120, "the deadlock repaired")
        took = time.monotonic() - injected
        with lock:
            repairs = [e for e in seen if e["kind"] == "repair"]
            failed = [e for e in seen if e["kind"] == "history-failed"]
        print(
            f"\nfull disk: deadlocked MO repaired and recovered {took:.1f} s after injection; repairs "
            f"{[r['outcome'] for r in repairs]} (load {os.getloadavg()[0]:.2f})"
        )
        assert [r["outcome"] for r in repairs] == ["repaired"]
        assert len(failed) == 1 and "memory only" in failed[0]["risk"]
        assert supervisor.poll() is None
    finally:
        supervisor.send_signal(signal.SIGTERM)
        _, err = supervisor.communicate(timeout=60)
        subscriber.undeclare()
        session.close()
    assert err.count("events are not written") == 1, err
    assert supervisor.returncode == 0, err
