"""A compromised service cannot pose as another: a process holding CAN's own credentials
publishes fake MotionDelta, VisualMotion and WorldState samples on a live stack for 15 s; none
reaches a subscriber, and the supervisor beside the stack neither diagnoses nor repairs
anything (the fakes would have made it diagnose the motor ``m``).  The figures are printed
beside the load average."""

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
from mbd.robot.keys import EVENT_KEYS
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.transport import open_client
from mbd.security.settings import IDENTITY_ENV, PASSWORD_ENV, SECURITY_ENV, service_identity_name
from mbd.supervision import EventKind, read_events
from tests.supervision.waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

SECONDS = 15.0
#: What the attacker sends, as the owners' own samples look: the motor commanded, the wheels
#: still, the camera seeing no motion (MO's and ME's); a world state that hides a stuck WM.
FAKES = {
    EVENT_KEYS["MotionDelta"]: {"command": [0.5, 0.0, 0.0], "wheels": [0.0, 0.0, 0.0, 0.0], "fake": True},
    EVENT_KEYS["VisualMotion"]: {"speed": 0.0, "fake": True},
    EVENT_KEYS["WorldState"]: {"ball": None, "fake": True},
}
ATTACKER = """
import json, sys, time
from mbd.robot.transport import open_client
fakes = json.loads(sys.argv[1]); seconds = float(sys.argv[2]); endpoint = sys.argv[3]
session = open_client(endpoint, role="stack")  # presents $MBD_IDENTITY: a service's own identity
sent = 0
end = time.monotonic() + seconds
while time.monotonic() < end:
    for key, value in fakes.items():
        session.put(key, json.dumps({**value, "t": time.time(), "seq": sent}))
        sent += 1
    time.sleep(0.02)
print(sent)
"""


def verdict(session: Any, timeout: float = 5.0) -> bool | None:
    for reply in session.get("robot/supervisor/health", timeout=timeout):
        if reply.ok is not None:
            answer = json.loads(reply.ok.payload.to_bytes())
            return None if "error" in answer else bool(answer.get("healthy"))
    return None


@pytest.fixture
def supervised(tmp_path: Path) -> Iterator[tuple[Stack, zenoh.Session, Path]]:
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    stack.start(timeout=90)
    events = tmp_path / "events.jsonl"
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
        yield stack, session, events
    finally:
        supervisor.send_signal(signal.SIGTERM)
        supervisor.wait(timeout=60)
        session.close()
        stack.stop()


@pytest.mark.timeout(400)
def test_fake_samples_from_another_services_identity_never_reach_the_supervisor(
    supervised: tuple[Stack, zenoh.Session, Path],
) -> None:
    stack, session, events = supervised
    identity = stack.security.service_identities(["CAN"])[service_identity_name("CAN")]
    assert identity.password
    received: list[str] = []
    subscribers = [
        session.declare_subscriber(
            key, lambda s: received.append(str(s.key_expr)) if b'"fake"' in s.payload.to_bytes() else None
        )
        for key in FAKES
    ]
    before = len(read_events(events))
    env = {
        **os.environ,
        SECURITY_ENV: str(stack.security.source),
        IDENTITY_ENV: identity.name,
        PASSWORD_ENV: identity.password,
    }
    attacker = subprocess.run(
        [sys.executable, "-c", ATTACKER, json.dumps(FAKES), str(SECONDS), stack.endpoint],
        env=env,
        capture_output=True,
        text=True,
        timeout=SECONDS + 60,
    )
    assert attacker.returncode == 0, attacker.stderr[-2000:]
    sent = int(attacker.stdout.split()[-1])
    verdicts: list[bool | None] = []
    done = threading.Event()
    deadline = time.monotonic() + 3.0  # what the fakes would have changed shows within the settle time
    while time.monotonic() < deadline and not done.is_set():
        verdicts.append(verdict(session, 5.0))
        time.sleep(0.2)
    for subscriber in subscribers:
        subscriber.undeclare()
    during = read_events(events)[before:]
    diagnoses = [e for e in during if e.KIND in (EventKind.DIAGNOSIS, EventKind.PLAN, EventKind.REPAIR_STARTED)]
    refused = [line for line in stack.refusals() if identity.name in line]
    print(
        f"\n{sent} fake samples from {identity.name} on {len(FAKES)} keys in {SECONDS:.0f} s: "
        f"{len(received)} reached a subscriber, {len(diagnoses)} wrong diagnoses or repairs, "
        f"verdicts after {sum(v is True for v in verdicts)} healthy of {len(verdicts)}; "
        f"hub refusal lines naming it: {len(refused)} (load {os.getloadavg()[0]:.2f})"
    )
    assert sent > 100
    assert received == []
    assert diagnoses == [], [e.KIND.value for e in diagnoses]
    assert refused, "the hub logs the refused puts"
    assert True in verdicts


MALFORMED = [
    b"\x00not json",
    b"[1, 2, 3]",
    b'{"delta": "north", "frames": 5, "command": null}',
    b'{"frames": [[384, "zz"]], "delta": [1, 2]}',
    b"{" * 5000,
]
GARBLER = """
import sys, time
from mbd.robot.transport import open_client
endpoint, key, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
payloads = [bytes.fromhex(p) for p in sys.argv[4:]]
session = open_client(endpoint, role="stack")  # presents $MBD_IDENTITY: the key owner's own identity
sent = 0
end = time.monotonic() + seconds
while time.monotonic() < end:
    session.put(key, payloads[sent % len(payloads)])
    sent += 1
    time.sleep(0.005)
print(sent)
"""


def agent_problems(session: Any) -> list[str]:
    for reply in session.get("robot/observers/state", timeout=5.0):
        if reply.ok is not None:
            return [str(p) for p in json.loads(reply.ok.payload.to_bytes()).get("problems", [])]
    return []


@pytest.mark.timeout(400)
def test_malformed_samples_from_the_keys_own_identity_make_the_observation_unknown_not_a_restart_storm(
    supervised: tuple[Stack, zenoh.Session, Path],
) -> None:
    stack, session, events = supervised
    before = len(read_events(events))
    sent: dict[str, int] = {}
    for component, connection in (("MO", "MotionDelta"), ("CAN", "CAN_1")):
        identity = stack.security.service_identities([component])[service_identity_name(component)]
        assert identity.password
        env = {
            **os.environ,
            SECURITY_ENV: str(stack.security.source),
            IDENTITY_ENV: identity.name,
            PASSWORD_ENV: identity.password,
        }
        garbler = subprocess.run(
            [sys.executable, "-c", GARBLER, stack.endpoint, EVENT_KEYS[connection], "2", *(p.hex() for p in MALFORMED)],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert garbler.returncode == 0, garbler.stderr[-2000:]
        sent[connection] = int(garbler.stdout.split()[-1])
    healthy_again = wait_for(lambda: verdict(session) is True and time.monotonic(), 60, "healthy after the garbage")
    time.sleep(3.0)
    during = read_events(events)[before:]
    repairs = [e for e in during if e.KIND in (EventKind.REPAIR_STARTED, EventKind.REPAIR)]
    problems = [p for p in agent_problems(session) if "cannot be read" in p]
    print(
        f"\nmalformed samples: {sent} in 2 s each; repairs {len(repairs)}, events "
        f"{sorted({e.KIND.value for e in during})}; the hub's observers said {len(problems)} lines "
        f"({problems[:2]}); healthy again (load {os.getloadavg()[0]:.2f})"
    )
    assert healthy_again
    assert repairs == [], [getattr(e, "components", e) for e in repairs]
    assert problems, "the observers say the samples could not be read"
    assert len(problems) <= 2 * 8  # once per observer of the two connections and run, not once per sample
