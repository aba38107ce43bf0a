"""A SIGKILLed launcher leaves no stack process behind: every child dies with it (PR_SET_PDEATHSIG)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import psutil
import pytest

from mbd.observers.session import free_endpoint

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def test_every_stack_process_dies_with_a_sigkilled_launcher() -> None:
    command = [sys.executable, "-m", "mbd", "robot", "--endpoint", free_endpoint(), "--duration", "300"]
    launcher = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    children: list[psutil.Process] = []
    try:
        assert launcher.stdout is not None
        line = launcher.stdout.readline()
        assert "robot stack up" in line, line
        children = psutil.Process(launcher.pid).children(recursive=True)
        assert len(children) >= 12  # the simulator and eleven services
    finally:
        launcher.send_signal(signal.SIGKILL)
        launcher.wait()
    deadline = time.monotonic() + 10
    alive = children
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    for proc in alive:  # leave nothing running, even when the test fails
        proc.kill()
    assert alive == []
