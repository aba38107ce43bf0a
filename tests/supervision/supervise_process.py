"""`mbd supervise` as a child process of a live supervision test, attached to a running stack."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mbd.robot.launcher.stack import DEFAULT_MODEL

__all__ = ["start_supervise"]


def start_supervise(
    endpoint: str, events: Path, history: Path, observers: str = "robot-stack", duration: float = 240
) -> subprocess.Popen[str]:
    """``mbd supervise`` of the shipped robot model on ``endpoint``, in a session of its own,
    its events and history in the files given; stderr piped (read it when it failed)."""
    command = [
        sys.executable, "-m", "mbd", "supervise", str(DEFAULT_MODEL), "--connect", endpoint,
        "--observers", observers, "--events", str(events), "--history", str(history), "--duration", f"{duration:g}",
    ]  # fmt: skip
    return subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
