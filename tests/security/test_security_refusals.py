"""Who may control the live stack: sessions without credentials, with a wrong password, with a
certificate from another CA, and an observer identity are refused by Zenoh; the stack logs it.

Real stacks (every service its own process) behind their hub, real Zenoh sessions on loopback.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest
import zenoh

from mbd.observers.session import free_endpoint, open_session
from mbd.robot.keys import fault_key
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.security import apply_session_security, load_security
from mbd.security.pki import init_security

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

STOP_WM: tuple[str, dict[str, object]] = ("robot/launcher/stop", {"component": "WM"})
EXIT_MO: tuple[str, dict[str, object]] = (fault_key("MO"), {"kind": "exit", "code": 1})


def plain_config(endpoint: str) -> zenoh.Config:
    """A Zenoh peer configured by hand, as anyone on the machine could: no project code involved."""
    config: zenoh.Config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return config


def answers(session: zenoh.Session, key: str, request: dict[str, object], timeout: float = 2.0) -> list[bytes]:
    """The success answers to one query."""
    return [
        r.ok.payload.to_bytes()
        for r in session.get(key, payload=json.dumps(request), timeout=timeout)
        if r.ok is not None
    ]


def pids(stack: Stack, component: str) -> tuple[int, ...]:
    assert stack.control is not None
    status = stack.control.status(component)
    assert status.state == "running", status
    return status.pids


def wait_refusal(stack: Stack, words: str, timeout: float = 10.0) -> list[str]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = [line for line in stack.refusals() if words in line]
        if found:
            return found
        time.sleep(0.1)
    pytest.fail(f"the stack logged no refusal with {words!r}: {stack.refusals()}")


def attempt_control(stack: Stack, session: zenoh.Session) -> None:
    """Stop WM and make MO exit: neither may succeed, and both keep running."""
    before = pids(stack, "WM"), pids(stack, "MO")
    time.sleep(0.5)  # the session has had every chance to connect
    assert answers(session, *STOP_WM) == []
    assert answers(session, *EXIT_MO) == []
    time.sleep(1.0)
    assert (pids(stack, "WM"), pids(stack, "MO")) == before


@pytest.fixture(scope="module")
def default_stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    """A stack with no security file: its own credentials, made on first start."""
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path_factory.mktemp("logs"))
    running.start(timeout=150)
    try:
        yield running
    finally:
        running.stop()


def test_with_no_security_file_a_plain_session_cannot_stop_wm_nor_make_mo_exit(default_stack: Stack) -> None:
    session = zenoh.open(plain_config(default_stack.endpoint))
    try:
        attempt_control(default_stack, session)
    finally:
        session.close()
    wait_refusal(default_stack, "presented no credentials")
    assert default_stack.security.generated
    assert stat_mode(default_stack.security.source) == 0o600


def stat_mode(path: Path) -> int:
    return os.stat(path).st_mode & 0o777


def test_a_session_with_a_wrong_password_is_refused_and_logged(default_stack: Stack) -> None:
    config = plain_config(default_stack.endpoint)
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": "supervisor", "password": "not-the-password"}))
    session = zenoh.open(config)
    try:
        attempt_control(default_stack, session)
    finally:
        session.close()
    wait_refusal(default_stack, "wrong user or password")


def test_an_authenticated_observer_reads_data_but_cannot_control(default_stack: Stack) -> None:
    session = open_session(connect=[default_stack.endpoint], role="observer")
    try:
        seen: list[str] = []
        subscriber = session.declare_subscriber("robot/motion/delta", lambda sample: seen.append(str(sample.key_expr)))
        assert answers(session, "robot/launcher/components", {})  # the read-only launcher keys answer
        attempt_control(default_stack, session)
        assert answers(session, "robot/launcher/restart", {"stop": ["WM"], "start": ["WM"]}) == []
        assert answers(session, "robot/motion/drive", {"speeds": [1, 1, 1, 1]}) == []  # no drive commands either
        assert answers(session, "robot/**", {}) == []  # a wildcard reaches no control queryable
        subscriber.undeclare()
        assert seen, "the observer identity reads the data keys"
    finally:
        session.close()
    wait_refusal(default_stack, "access control refused observer: query on robot/launcher/stop")
    wait_refusal(default_stack, "access control refused observer: query on robot/MO/@fault")


def test_the_supervisor_identity_controls_the_stack(default_stack: Stack) -> None:
    session = open_session(connect=[default_stack.endpoint], role="supervisor")
    try:
        (ready,) = answers(session, "robot/launcher/wait_ready", {"component": "WM", "timeout": 1.0}, timeout=10.0)
        assert json.loads(ready) == {"ready": True}
        (spawned,) = answers(session, fault_key("PL"), {"kind": "spawn", "count": 1}, timeout=5.0)
        assert json.loads(spawned)["ok"] is True
    finally:
        session.close()


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The deployment's security file, and one made by another CA."""
    ours = init_security(tmp_path_factory.mktemp("ours"))
    theirs = init_security(tmp_path_factory.mktemp("theirs"))
    return ours, theirs


@pytest.fixture(scope="module")
def tls_stack(pki: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    port = free_endpoint().rsplit(":", 1)[1]
    running = Stack(
        DEFAULT_MODEL, endpoint=f"tls/127.0.0.1:{port}", log_dir=tmp_path_factory.mktemp("logs"), security=pki[0]
    )
    running.start(timeout=150)
    try:
        yield running
    finally:
        running.stop()


def test_a_certificate_from_another_ca_is_refused_even_with_the_right_password(
    tls_stack: Stack, pki: tuple[Path, Path], tmp_path: Path
) -> None:
    ours, theirs = load_security(pki[0]), load_security(pki[1])
    # the right password, but the certificate and the trusted CA of another deployment
    forged = tmp_path / "forged.toml"
    for name in ("ca.pem", "supervisor.pem", "supervisor-key.pem"):
        shutil.copy(pki[1].parent / name, tmp_path / name)
    password = ours.identities["supervisor"].password
    forged.write_text(
        f'[tls]\nroot_ca = "ca.pem"\n[identity.supervisor]\npassword = "{password}"\n'
        'certificate = "supervisor.pem"\nkey = "supervisor-key.pem"\n'
    )
    forged.chmod(0o600)
    config = plain_config(tls_stack.endpoint)
    apply_session_security(config, load_security(forged), "supervisor", connect=[tls_stack.endpoint])
    session = zenoh.open(config)
    try:
        attempt_control(tls_stack, session)
    finally:
        session.close()
    wait_refusal(tls_stack, "TLS refused a link")
    assert theirs.tls is not None and ours.tls is not None


def test_over_tls_the_supervisor_identity_controls_the_stack(tls_stack: Stack, pki: tuple[Path, Path]) -> None:
    session = open_session(connect=[tls_stack.endpoint], role="supervisor", security=load_security(pki[0]))
    try:
        (ready,) = answers(session, "robot/launcher/wait_ready", {"component": "WM", "timeout": 1.0}, timeout=10.0)
        assert json.loads(ready) == {"ready": True}
    finally:
        session.close()


COMMANDS = [
    ["observe", str(DEFAULT_MODEL), "--connect", "tcp/10.231.0.9:7447", "--duration", "1"],
    ["robot", "--listen", "tcp/10.231.0.9:7447", "--duration", "1"],
    ["robot", "--listen", "tcp/0.0.0.0:7447", "--duration", "1"],
    ["inject", "deadlock", "MO", "--endpoint", "tcp/10.231.0.9:7447"],
    ["demo", "--endpoint", "tcp/10.231.0.9:7447", "--duration", "1"],
    ["supervise", str(DEFAULT_MODEL), "--connect", "tcp/10.231.0.9:7447", "--duration", "1"],
]


@pytest.mark.parametrize(
    "command", COMMANDS, ids=lambda c: c[0] + " " + c[2 if c[0] in ("observe", "supervise") else 1]
)
def test_a_plain_tcp_endpoint_off_loopback_is_refused_by_every_command(command: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "mbd", *command], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done
    assert done.stderr.count("\n") == 1, done.stderr
    assert "not on loopback" in done.stderr and "tls/" in done.stderr
    assert "Traceback" not in done.stderr


def test_mbd_observe_reads_process_counts_from_the_launcher_with_the_observer_identity(default_stack: Stack) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mbd",
            "observe",
            str(DEFAULT_MODEL),
            "--connect",
            default_stack.endpoint,
            "--process-status",
            "robot/launcher/processes",
            "--duration",
            "6",
            "--format",
            "json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    changes = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    processes = {c["atom"]: c["value"] for c in changes if c["atom"].startswith("correct_processes(")}
    assert processes and all(processes.values()), done.stdout[-2000:] + done.stderr[-2000:]
