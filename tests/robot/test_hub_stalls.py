"""A stalled or dead launcher never freezes the bus: the hub's log never blocks it.

The hub (``mbd.robot.launcher.router``) logs into a pipe its launcher reads; a launcher
under SIGSTOP reads nothing, and a hub that waited on that pipe would stop routing
every key of the stack.  The figures are printed beside the load average.
"""

from __future__ import annotations

import glob
import logging
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Iterator

import psutil
import pytest
import zenoh

import mbd.robot.launcher.stack
from mbd.observers.session import free_endpoint
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group
from mbd.robot.launcher.stack import Stack
from mbd.robot.transport import open_client

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

#: Keys of three services that publish on their own (no launcher in their path).
FLOWING = ("robot/sonar/scan", "robot/motion/delta", "robot/laser/scan")


class Arrivals:
    """Arrival times of the samples on each key of :data:`FLOWING`."""

    def __init__(self, session: zenoh.Session) -> None:
        self.times: dict[str, list[float]] = {key: [] for key in FLOWING}
        self._lock = threading.Lock()
        self._subscribers = [session.declare_subscriber(key, self._on) for key in FLOWING]

    def _on(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.times[str(sample.key_expr)].append(time.monotonic())

    def largest_gap(self, start: float, end: float) -> dict[str, float]:
        """Per key, the longest time without a sample within ``[start, end]``."""
        gaps: dict[str, float] = {}
        with self._lock:
            for key, times in self.times.items():
                inside = [start] + [t for t in times if start <= t <= end] + [end]
                gaps[key] = max(b - a for a, b in zip(inside, inside[1:]))
        return gaps


@pytest.fixture
def launcher(tmp_path) -> Iterator[tuple[subprocess.Popen[bytes], str]]:
    endpoint = free_endpoint()
    process = popen_dying_with_parent(
        [
            sys.executable,
            "-m",
            "mbd",
            "robot",
            "--endpoint",
            endpoint,
            "--duration",
            "600",
            "--log-dir",
            str(tmp_path / "logs"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline().decode()
        assert "robot stack up" in line, line + process.stdout.read().decode()[-2000:]
        yield process, endpoint
    finally:
        os.killpg(process.pid, signal.SIGCONT)
        stop_process_group(process, 20)


def ask_status(session: zenoh.Session, timeout: float) -> bool:
    """True when the launcher answered ``robot/launcher/status`` within ``timeout`` s."""
    return any(reply.ok is not None for reply in session.get("robot/launcher/status", timeout=timeout))


def test_a_launcher_stopped_for_ten_seconds_never_stops_the_keys_and_answers_again_after_sigcont(
    launcher: tuple[subprocess.Popen[bytes], str],
) -> None:
    process, endpoint = launcher
    session = open_client(endpoint, role="observer")
    try:
        arrivals = Arrivals(session)
        time.sleep(2.0)
        stopped = time.monotonic()
        os.kill(process.pid, signal.SIGSTOP)  # the launcher alone, as `kill -STOP` of `mbd robot` does
        time.sleep(10.0)
        continued = time.monotonic()
        os.kill(process.pid, signal.SIGCONT)
        gaps = arrivals.largest_gap(stopped, continued)
        answered = None
        while time.monotonic() - continued < 20.0:
            if ask_status(session, 1.0):
                answered = time.monotonic() - continued
                break
        print(
            f"\nlauncher SIGSTOP 10 s: largest gap per key {', '.join(f'{k} {v:.2f} s' for k, v in gaps.items())}; "
            f"launcher answers {answered if answered is None else round(answered, 2)} s after SIGCONT "
            f"(load {os.getloadavg()[0]:.2f})"
        )
        assert all(gap < 5.0 for gap in gaps.values()), gaps  # the bus went on (a blocked hub: ~10 s on every key)
        assert answered is not None, "the launcher never answered again after SIGCONT"
        assert process.poll() is None
    finally:
        session.close()


def hub_pid(stack: Stack) -> int:
    assert stack.router is not None and stack.router.process is not None
    return stack.router.process.pid


def healthy_from_outside(session: zenoh.Session, stack: Stack, since: float, timeout: float) -> float | None:
    """Seconds from ``since`` until every component's token is on the hub, the services publish and
    the launcher answers, from a session of its own; None when that did not happen within ``timeout``."""
    start = time.monotonic()
    wanted = {f"robot/alive/{c}" for c in stack.order}
    while time.monotonic() - start < timeout:
        try:
            tokens = {str(r.ok.key_expr) for r in session.liveliness().get("robot/alive/**", timeout=1.0) if r.ok}
            fresh = Arrivals(session)
            time.sleep(0.3)
            flowing = all(fresh.times[key] for key in FLOWING)
            if wanted <= tokens and flowing and ask_status(session, 1.0) and stack.healthy():
                return time.monotonic() - since
        except zenoh.ZError:
            pass
        time.sleep(0.1)
    return None


def test_a_sigkilled_hub_is_noticed_started_again_and_the_stack_is_healthy_again(
    stack: Stack,
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.WARNING, logger="mbd.robot.launcher.stack")
    first = hub_pid(stack)
    assert not glob.glob(f"/tmp/mbd-users-{first}-*")  # the hub read its passwords and removed the file
    session = open_client(stack.endpoint, role="observer")
    try:
        killed = time.monotonic()
        os.kill(first, signal.SIGKILL)
        while not stack.hub_restarts and time.monotonic() - killed < 10:
            time.sleep(0.02)
        assert stack.hub_restarts, "the launcher never noticed its hub died"
        noticed = stack.hub_restarts[0] - killed
        healthy = healthy_from_outside(session, stack, killed, 60.0)
        print(
            f"\nhub SIGKILL: noticed after {noticed:.2f} s, the stack healthy again "
            f"{healthy if healthy is None else round(healthy, 2)} s after the kill "
            f"(load {os.getloadavg()[0]:.2f})"
        )
        assert healthy is not None, "the stack did not become healthy again with a new hub"
        assert hub_pid(stack) != first
        assert any("died" in r.getMessage() for r in caplog.records)  # and it said so
        assert not glob.glob(f"/tmp/mbd-users-{hub_pid(stack)}-*")
        assert not stack.failed.is_set()
    finally:
        session.close()


def test_a_hub_that_keeps_dying_stops_the_whole_stack_cleanly(stack: Stack, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(mbd.robot.launcher.stack, "HUB_RESTARTS", 0)
    processes = [psutil.Process(pid) for pid in stack.pids()]
    killed = time.monotonic()
    os.kill(hub_pid(stack), signal.SIGKILL)
    assert stack.failed.wait(10), "the launcher never noticed its hub died"
    noticed = time.monotonic() - killed
    assert "stopping the stack" in stack.failure
    deadline = time.monotonic() + 30
    while any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in processes) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [p.pid for p in processes if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    print(
        f"\nhub dead past its restart budget: noticed after {noticed:.2f} s, stack stopped after "
        f"{time.monotonic() - killed:.1f} s (load {os.getloadavg()[0]:.2f})"
    )
    assert left == []


def test_a_password_folder_of_a_dead_process_is_removed_by_the_next_one(tmp_path) -> None:
    from mbd.security import resolve_security
    from mbd.security.zenoh_config import remove_user_dictionaries, user_dictionary

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    orphan = Path(tempfile.gettempdir()) / f"mbd-users-{dead.pid}-orphan"
    orphan.mkdir(mode=0o700)
    (orphan / "users.txt").write_text("stack:secret\n")
    try:
        made = user_dictionary(resolve_security(None))
        assert not orphan.exists()
        assert made.exists() and made.stat().st_mode & 0o077 == 0
    finally:
        remove_user_dictionaries()
        shutil.rmtree(orphan, ignore_errors=True)
