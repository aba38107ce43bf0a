"""A ROS-2-shaped robot for tests: a plain Zenoh router and the example nodes, as child processes."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator, Sequence

from mbd.observers.session import free_endpoint
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

REPO = Path(__file__).resolve().parents[3]
NODES = REPO / "examples" / "ros2" / "nodes"
ROUTER = NODES / "router.py"
NODE = NODES / "ros2_node.py"


def _start(argv: Sequence[str], timeout: float = 20.0) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    process = popen_dying_with_parent(
        [sys.executable, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        env=env,
    )
    assert process.stdout is not None
    line = process.stdout.readline().decode()
    if not line.startswith("ready"):
        stop_process_group(process, 2.0)
        error = process.stderr.read().decode() if process.stderr else ""
        raise RuntimeError(f"{argv} did not start: {line!r} {error[-2000:]}")
    return process


class Robot:
    """A router on a free loopback port and the nodes started on it."""

    def __init__(self) -> None:
        self.endpoint = free_endpoint()
        self.router = _start([str(ROUTER), "--listen", self.endpoint])
        self.nodes: list[subprocess.Popen[bytes]] = []

    def node(self, role: str, *options: str) -> subprocess.Popen[bytes]:
        process = _start([str(NODE), role, "--router", self.endpoint, *options])
        self.nodes.append(process)
        return process

    def stop(self, process: subprocess.Popen[bytes]) -> None:
        stop_process_group(process, 2.0)

    def close(self) -> None:
        for process in [*self.nodes, self.router]:
            stop_process_group(process, 2.0)


def wait_for(predicate: Any, timeout: float = 10.0, step: float = 0.05) -> Any:
    """The first true value of ``predicate()`` within ``timeout`` seconds, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return None


def robot() -> Iterator[Robot]:
    """Body of the ``robot`` fixture."""
    started = Robot()
    try:
        yield started
    finally:
        started.close()
