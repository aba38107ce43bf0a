"""A stalled or dead launcher never freezes the bus: the hub's log never blocks it.

The hub (``robot.launcher.router``) logs into a pipe its launcher reads; a launcher
under SIGSTOP reads nothing, and a hub that waited on that pipe would stop routing
every key of the stack.  The figures are printed beside the load average.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from typing import Iterator

import pytest
import zenoh

from mbd.repair.local_process import popen_dying_with_parent, stop_process_group
from observers.session import free_endpoint
from robot.transport import open_client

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
def launcher(tmp_path) -> Iterator[tuple[subprocess.Popen[bytes], str]]:  # type: ignore[no-untyped-def]
    endpoint = free_endpoint()
    process = popen_dying_with_parent(
        [sys.executable, "-m", "mbd", "robot", "--endpoint", endpoint, "--duration", "600", "--log-dir", str(tmp_path / "logs")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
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
        print(f"\nlauncher SIGSTOP 10 s: largest gap per key {', '.join(f'{k} {v:.2f} s' for k, v in gaps.items())}; "
              f"launcher answers {answered if answered is None else round(answered, 2)} s after SIGCONT "
              f"(load {os.getloadavg()[0]:.2f})")
        assert all(gap < 5.0 for gap in gaps.values()), gaps  # the bus went on (a blocked hub: ~10 s on every key)
        assert answered is not None, "the launcher never answered again after SIGCONT"
        assert process.poll() is None
    finally:
        session.close()  # type: ignore[no-untyped-call]
