"""A supervisor outlives its stack's worst moments: while the hub is stopped (SIGSTOP) the
supervisor diagnoses nothing, answers its health as unknown, says so once in its events
(``stack-unavailable``, then ``stack-back``) and supervises again when the hub returns."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.supervision import EventKind, read_events
from observers.session import free_endpoint
from robot.launcher.stack import DEFAULT_MODEL, Stack
from robot.transport import open_client

from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start(timeout=90)
    try:
        yield running
    finally:
        assert running.router is not None and running.router.process is not None
        os.kill(running.router.process.pid, signal.SIGCONT)
        running.stop()



def health(session: Any, timeout: float = 5.0) -> dict[str, Any]:
    for reply in session.get("robot/supervisor/health", timeout=timeout):
        if reply.ok is not None:
            return dict(json.loads(reply.ok.payload.to_bytes()))
    return {}


@pytest.mark.xfail(strict=False, reason=(
    "known gap: after a 20 s hub stall the supervisor attached to the hub's observer agent never hears "
    "the launcher again (no stack-back), and with the observers in its own process the patrolling robot "
    "keeps showing passing drive inconsistencies for more than 60 s; both are open work"))
@pytest.mark.timeout(300)
def test_a_hub_stopped_for_twenty_seconds_leaves_the_supervisor_running_silent_and_back_after_sigcont(
    stack: Stack, tmp_path: Path,
) -> None:
    events = tmp_path / "events.jsonl"
    supervisor = subprocess.Popen(
        [sys.executable, "-m", "mbd", "supervise", str(DEFAULT_MODEL), "--connect", stack.endpoint,
         "--observers", "robot-stack", "--events", str(events), "--history", str(tmp_path / "history.json"),
         "--duration", "240"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    session = open_client(stack.endpoint, role="operator")
    try:
        wait_for(lambda: health(session).get("healthy"), 120, "a healthy stack")
        assert stack.router is not None and stack.router.process is not None
        hub = stack.router.process.pid
        before = len(read_events(events))
        os.kill(hub, signal.SIGSTOP)
        time.sleep(20.0)
        continued = time.monotonic()
        os.kill(hub, signal.SIGCONT)
        try:
            back = wait_for(lambda: health(session, 1.0).get("healthy") and time.monotonic(), 60, "healthy after SIGCONT")
        except AssertionError:
            supervisor.terminate()
            raise AssertionError(f"{[e.KIND.value for e in read_events(events)[before:]]}; "
                                 f"{supervisor.communicate(timeout=60)[1][-3000:]}") from None
        seen = read_events(events)[before:]
        kinds = [e.KIND for e in seen]
        print(f"\nhub SIGSTOP 20 s: the supervisor healthy again {back - continued:.2f} s after SIGCONT; "
              f"events {[k.value for k in kinds if k is not EventKind.OBSERVATION]} (load {os.getloadavg()[0]:.2f})")
        assert supervisor.poll() is None, supervisor.stderr.read() if supervisor.stderr else ""
        assert kinds.count(EventKind.STACK_UNAVAILABLE) == 1 and kinds.count(EventKind.STACK_BACK) == 1
        silent = kinds[:kinds.index(EventKind.STACK_BACK)]  # the stall, and the silence said
        assert not {EventKind.DIAGNOSIS, EventKind.PLAN, EventKind.REPAIR_STARTED} & set(silent), silent
        after = [e for e in seen if e.KIND is EventKind.DIAGNOSIS]
        if after:  # the stall may have broken a service for real (its session's lease ran out): then repaired
            print(f"after the stall: diagnoses {[list(map(list, e.diagnoses)) for e in after]}")  # type: ignore[attr-defined]
    finally:
        if supervisor.poll() is None:
            supervisor.send_signal(signal.SIGTERM)
            supervisor.wait(timeout=60)
        session.close()
