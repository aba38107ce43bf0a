"""Floods never change the verdict: ``robot/supervisor/health`` is served from a bounded queue
(one more is answered "busy" at once), and a flood of ``robot/launcher/status`` queries does not
turn a healthy verdict false: no verdict read during either flood is unhealthy.  The figures are printed beside the load average."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import pytest
import zenoh

from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.transport import open_client
from mbd.supervision import EventKind, read_events

from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

FLOOD = 3000


@pytest.fixture
def supervised(tmp_path: Path) -> Iterator[tuple[Stack, zenoh.Session]]:
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    stack.start(timeout=90)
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
            str(tmp_path / "events.jsonl"),
            "--history",
            str(tmp_path / "history.json"),
            "--duration",
            "240",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    session = open_client(stack.endpoint, role="operator")
    try:
        wait_for(lambda: verdict(session) is True, 120, "a healthy stack")
        yield stack, session
    finally:
        supervisor.send_signal(signal.SIGTERM)
        supervisor.wait(timeout=60)
        session.close()
        stack.stop()


REASONS: list[dict[str, Any]] = []


def verdict(session: Any, timeout: float = 5.0) -> bool | None:
    """The supervisor's verdict; None when it did not answer one (busy, or silent)."""
    for reply in session.get("robot/supervisor/health", timeout=timeout):
        if reply.ok is not None:
            answer = json.loads(reply.ok.payload.to_bytes())
            if "error" not in answer and not answer.get("healthy"):
                REASONS.append(answer)
            return None if "error" in answer else bool(answer.get("healthy"))
    return None


def flood(endpoint: str, key: str, count: int) -> dict[str, int]:
    """``count`` queries on ``key`` from the read-only identity, sent without waiting; what came back."""
    answers = {"ok": 0, "error": 0, "none": 0}
    lock = threading.Lock()
    session = open_client(endpoint, role="observer")
    try:

        def on_reply(reply: zenoh.Reply) -> None:
            with lock:
                if reply.ok is not None:
                    answers["error" if b'"error"' in reply.ok.payload.to_bytes() else "ok"] += 1
                else:
                    answers["none"] += 1

        for _ in range(count):
            session.get(key, on_reply, timeout=10.0)
        time.sleep(10.5)
    finally:
        session.close()
    return answers


@pytest.mark.timeout(300)
def test_a_flood_of_health_queries_is_answered_busy_and_another_asker_is_still_answered(
    supervised: tuple[Stack, zenoh.Session],
) -> None:
    stack, session = supervised
    REASONS.clear()
    results: list[dict[str, int]] = []
    thread = threading.Thread(target=lambda: results.append(flood(stack.endpoint, "robot/supervisor/health", FLOOD)))
    thread.start()
    waits: list[float] = []
    verdicts: list[bool | None] = []
    time.sleep(0.2)
    while thread.is_alive():
        asked = time.monotonic()
        verdicts.append(verdict(session, 10.0))
        waits.append(time.monotonic() - asked)
        time.sleep(0.1)
    thread.join()
    answers = results[0]
    print(
        f"\nhealth flood of {FLOOD}: {answers}; another asker answered in at most {max(waits):.2f} s, "
        f"verdicts {sum(v is True for v in verdicts)} healthy, {sum(v is None for v in verdicts)} busy, "
        f"{sum(v is False for v in verdicts)} unhealthy of {len(verdicts)} (load {os.getloadavg()[0]:.2f})"
    )
    # bounded: every query answered at once, by a verdict or by "busy", none left to time out behind the
    # flood (on a quiet machine the supervisor may keep up and answer every one with a verdict)
    assert answers["none"] == 0 and answers["ok"] + answers["error"] > 0
    # whatever another asker got (a verdict, or "busy"), never an unhealthy one: no observation made
    # unknown, no process-control failure, and the patrolling robot's passing inconsistency (its drive
    # command ahead of its wheels for a moment) is no verdict
    assert True in verdicts
    assert False not in verdicts, [json.dumps(r) for r in REASONS][:3]


@pytest.mark.timeout(300)
def test_a_flood_of_launcher_status_queries_never_changes_the_verdict(supervised: tuple[Stack, zenoh.Session]) -> None:
    stack, session = supervised
    results: list[dict[str, int]] = []
    thread = threading.Thread(target=lambda: results.append(flood(stack.endpoint, "robot/launcher/status", FLOOD)))
    thread.start()
    verdicts: list[bool | None] = []
    REASONS.clear()
    while thread.is_alive():
        verdicts.append(verdict(session, 10.0))
        time.sleep(0.1)
    thread.join()
    print(
        f"\nlauncher status flood of {FLOOD}: {results[0]}; verdicts {sum(v is True for v in verdicts)} healthy, "
        f"{sum(v is False for v in verdicts)} unhealthy of {len(verdicts)} (load {os.getloadavg()[0]:.2f}); "
        f"unhealthy: {[json.dumps(r) for r in REASONS][:5]}"
    )
    # the flood never leads to a diagnosis nor a repair, and never to an unhealthy verdict: the last
    # listing stands while the launcher is busy, and a passing inconsistency is no verdict
    assert True in verdicts
    assert False not in verdicts, [json.dumps(r) for r in REASONS][:3]
    diagnosed = [
        e.KIND.value
        for e in read_events(stack.log_dir.parent / "events.jsonl")  # type: ignore[union-attr]
        if e.KIND in (EventKind.DIAGNOSIS, EventKind.PLAN, EventKind.REPAIR_STARTED)
    ]
    assert diagnosed == [], (diagnosed, json.dumps(REASONS[-3:]))
