"""A supervisor started beside a stack where a fault already stands never says healthy first:
every health answer from its first moment until its diagnosis is unhealthy (what it has not
seen yet is unknown), with its observers in the hub's agent or in its own process."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.observers.session import free_endpoint
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.transport import open_client
from mbd.supervision import EventKind, read_events

from .supervise_process import start_supervise

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start(timeout=90)
    try:
        yield running
    finally:
        running.stop()


def health(session: Any) -> dict[str, Any] | None:
    for reply in session.get("robot/supervisor/health", timeout=1.0):
        if reply.ok is not None:
            answer = dict(json.loads(reply.ok.payload.to_bytes()))
            return None if "error" in answer else answer
    return None


@pytest.mark.timeout(300)
@pytest.mark.parametrize("observers", ["robot-stack", "robot-stack-here"])
def test_a_supervisor_started_beside_a_deadlocked_can_never_says_healthy_before_its_diagnosis(
    stack: Stack,
    tmp_path: Path,
    observers: str,
) -> None:
    events = tmp_path / "events.jsonl"
    session = open_client(stack.endpoint, role="operator")
    supervisor = None
    try:
        inject("deadlock", "CAN", session=session)
        time.sleep(2.0)  # the fault stands before the supervisor starts
        supervisor = start_supervise(stack.endpoint, events, tmp_path / "history.json", observers)
        answers: list[dict[str, Any]] = []
        end = time.monotonic() + 120
        diagnosed = False
        while time.monotonic() < end and supervisor.poll() is None:
            answer = health(session)
            if answer is not None:
                answers.append(answer)
            kinds = [e.KIND for e in read_events(events)] if events.exists() else []
            if EventKind.DIAGNOSIS in kinds:
                diagnosed = True
                break
            time.sleep(0.02)
        assert diagnosed, (supervisor.poll(), answers[-1:])
        diagnosis = next(e for e in read_events(events) if e.KIND is EventKind.DIAGNOSIS)
        healthy = [a for a in answers if a.get("healthy")]
        print(
            f"\nstarted beside a deadlocked CAN (--observers {observers}): {len(answers)} health answers before "
            f"the diagnosis {[list(d) for d in diagnosis.diagnoses]}, {len(healthy)} healthy "  # type: ignore[attr-defined]
            f"(load {os.getloadavg()[0]:.2f})"
        )
        assert answers, "the supervisor never answered its health before its diagnosis"
        assert healthy == [], healthy[:2]
        assert ["CAN"] in [list(d) for d in diagnosis.diagnoses]  # type: ignore[attr-defined]
    finally:
        if supervisor is not None and supervisor.poll() is None:
            supervisor.send_signal(signal.SIGTERM)
            supervisor.wait(timeout=60)
        session.close()
