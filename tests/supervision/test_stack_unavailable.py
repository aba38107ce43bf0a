"""A supervisor outlives its stack's worst moments: while the hub is stopped (SIGSTOP) or dead
(SIGKILL, until the launcher started another) the supervisor diagnoses nothing, answers its health
as unknown, says so once in its events (``stack-unavailable``, then ``stack-back``) and supervises
again when the hub returns, with no diagnosis after it either."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.robot.launcher.stack import Stack
from mbd.robot.transport import open_client
from mbd.supervision import EventKind, event_to_json, read_events

from .running_stack import running_stack
from .supervise_process import start_supervise
from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    with running_stack(tmp_path) as running:
        yield running


def health(session: Any, timeout: float = 5.0) -> dict[str, Any]:
    for reply in session.get("robot/supervisor/health", timeout=timeout):
        if reply.ok is not None:
            return dict(json.loads(reply.ok.payload.to_bytes()))
    return {}


@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    ("observers", "fault"),
    [
        ("robot-stack", "sigstop"),  # the observers in the hub's agent
        ("robot-stack-here", "sigstop"),  # in the supervisor's own process
        ("robot-stack", "sigkill"),  # the hub killed: the launcher starts another, with another agent
    ],
)
def test_a_hub_stopped_for_twenty_seconds_leaves_the_supervisor_running_silent_and_back_after_sigcont(
    stack: Stack,
    tmp_path: Path,
    observers: str,
    fault: str,
) -> None:
    events = tmp_path / "events.jsonl"
    supervisor = start_supervise(stack.endpoint, events, tmp_path / "history.json", observers)
    session = open_client(stack.endpoint, role="operator")
    try:
        wait_for(lambda: health(session).get("healthy"), 120, "a healthy stack")
        assert stack.router is not None and stack.router.process is not None
        hub = stack.router.process.pid
        before = len(read_events(events))
        if fault == "sigkill":
            continued = time.monotonic()
            os.kill(hub, signal.SIGKILL)
        else:
            os.kill(hub, signal.SIGSTOP)
            time.sleep(20.0)
            continued = time.monotonic()
            os.kill(hub, signal.SIGCONT)
        try:
            # a hub restarted faster than the probe's silence (SIGKILL on a quiet machine) is never
            # unavailable: then there is no stack-back to wait for
            said = any(e.KIND is EventKind.STACK_UNAVAILABLE for e in read_events(events)[before:])
            resumed = (
                wait_for(
                    lambda: (
                        any(e.KIND is EventKind.STACK_BACK for e in read_events(events)[before:]) and time.monotonic()
                    ),
                    30,
                    "stack-back after SIGCONT",
                )
                if said or fault != "sigkill"
                else continued
            )
            back = wait_for(
                lambda: health(session, 1.0).get("healthy") and time.monotonic(), 60, "healthy after SIGCONT"
            )
        except AssertionError:
            print(f"\nthe last health answer: {health(session, 5.0)}")
            supervisor.terminate()
            raise AssertionError(
                f"{[event_to_json(e)[:400] for e in read_events(events)[before:] if e.KIND is not EventKind.OBSERVATION]}; "
                f"{supervisor.communicate(timeout=60)[1][-3000:]}"
            ) from None
        seen = read_events(events)[before:]
        kinds = [e.KIND for e in seen]
        print(
            f"\nhub {'SIGKILL' if fault == 'sigkill' else 'SIGSTOP 20 s'}, --observers {observers}: stack-back {resumed - continued:.2f} s and the "
            f"supervisor healthy again {back - continued:.2f} s after the signal's end; "
            f"events {[k.value for k in kinds if k is not EventKind.OBSERVATION]} (load {os.getloadavg()[0]:.2f})"
        )
        assert supervisor.poll() is None, supervisor.stderr.read() if supervisor.stderr else ""
        silences = 1 if fault != "sigkill" else kinds.count(EventKind.STACK_UNAVAILABLE)
        assert silences <= 1
        assert kinds.count(EventKind.STACK_UNAVAILABLE) == silences and kinds.count(EventKind.STACK_BACK) == silences
        # the services' sessions come back by themselves: nothing to diagnose, during the stall or after
        wrong = [e for e in seen if e.KIND in (EventKind.DIAGNOSIS, EventKind.PLAN, EventKind.REPAIR_STARTED)]
        assert not wrong, [event_to_json(e) for e in wrong]
    finally:
        if supervisor.poll() is None:
            supervisor.send_signal(signal.SIGTERM)
            supervisor.wait(timeout=60)
        session.close()
