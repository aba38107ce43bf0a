"""The shipped robot stack on a free endpoint for one live supervision test, stopped after it."""

from __future__ import annotations

import os
import signal
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

__all__ = ["running_stack"]


@contextmanager
def running_stack(tmp_path: Path) -> Iterator[Stack]:
    """A started :class:`Stack` (its logs under ``tmp_path``); a hub a failed test left stopped
    (SIGSTOP) is continued before the stack stops."""
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start(timeout=90)
    try:
        yield running
    finally:
        hub = running.router.process if running.router is not None else None
        if hub is not None and hub.poll() is None:
            os.kill(hub.pid, signal.SIGCONT)
        running.stop()
