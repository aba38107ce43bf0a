"""The example ROS 2 robot supervised end to end: a node killed and a node hung are
diagnosed and restarted, and the verdict is published on /diagnostics as ROS reads it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

from mbd.observers.ros2.participant import Participant
from mbd.observers.ros2.session import open_ros2_session
from mbd.observers.ros2.wire import Attachment
from mbd.supervision import EventKind, read_events
from tests.observers.ros2.ros2_helpers import REPO, Robot, wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

EXAMPLE = REPO / "examples" / "ros2"
ROLES = ("talker", "listener", "laser", "follower")


def nodes_of(pid: int) -> dict[str, int]:
    """The supervisor's launched nodes by role."""
    found: dict[str, int] = {}
    for child in psutil.Process(pid).children(recursive=True):
        try:
            line = child.cmdline()
            if child.status() == psutil.STATUS_ZOMBIE:
                continue
        except psutil.Error:
            continue
        if len(line) >= 3 and line[-2].endswith("ros2_node.py") and line[-1] in ROLES:
            found[line[-1]] = child.pid
    return found


def readme_commands() -> list[str]:
    """The commands of the README section "Supervise a ROS 2 robot"."""
    text = (REPO / "README.md").read_text()
    section = text.split("## Supervise a ROS 2 robot", 1)[1].split("\n## ", 1)[0]
    block = section.split("```sh", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.strip().splitlines() if line.strip() and not line.startswith("#")]


class DiagnosticsLog:
    """Every /diagnostics message received, decoded with rosbags, with its attachment."""

    def __init__(self, session: Any) -> None:
        self.received: list[tuple[Any, Attachment, float]] = []
        self._lock = threading.Lock()
        self.listener = Participant(session, "/diagnostics_reader")
        self.listener.subscription("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", self._on)

    def _on(self, msg: Any, attachment: Attachment | None) -> None:
        assert attachment is not None
        with self._lock:
            self.received.append((msg, attachment, time.time()))

    def statuses(self, component: str, since: int = 0) -> list[tuple[int, str]]:
        """(level, message) of ``component`` in every message from the ``since``-th on."""
        with self._lock:
            return [
                (s.level, s.message)
                for m, _, _ in self.received[since:]
                for s in m.status
                if s.name == f"mbd/{component}"
            ]

    def last(self) -> tuple[Any, Attachment, float]:
        with self._lock:
            return self.received[-1]


@pytest.mark.timeout(280)
def test_the_readme_commands_supervise_the_ros2_example_kill_and_hang(tmp_path: Path) -> None:
    commands = readme_commands()
    assert commands[0].startswith("python examples/ros2/nodes/router.py")
    assert commands[1].startswith("mbd supervise examples/ros2/robot.xml")
    robot = Robot()  # the router of the first command, on a free port
    events = tmp_path / "events.jsonl"
    argv = commands[1].split()[1:]
    argv = [a.replace("tcp/127.0.0.1:7447", robot.endpoint) for a in argv]
    argv += ["--events", str(events), "--history", str(tmp_path / "history.json"), "--duration", "240"]
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "MBD_ROS2_ROUTER": robot.endpoint,
        "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
    }
    supervisor = subprocess.Popen(
        [sys.executable, "-m", "mbd", *argv],
        cwd=REPO,
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    session = open_ros2_session([robot.endpoint])
    try:
        diagnostics = DiagnosticsLog(session)
        before = wait_for(lambda: (lambda n: n if len(n) == 4 else None)(nodes_of(supervisor.pid)), 60)
        assert before, "the four nodes did not start"
        assert wait_for(lambda: all((0, "healthy") in diagnostics.statuses(c) for c in ROLES), 60), (
            diagnostics.statuses("talker")[-3:]
        )

        # every field of what is published, decoded with rosbags
        msg, attachment, arrived = diagnostics.last()
        assert msg.__msgtype__ == "diagnostic_msgs/msg/DiagnosticArray"
        assert abs(msg.header.stamp.sec + msg.header.stamp.nanosec / 1e9 - arrived) < 5 and msg.header.frame_id == ""
        assert [s.name for s in msg.status] == [f"mbd/{c}" for c in sorted(ROLES)]
        for status in msg.status:
            component = status.name.removeprefix("mbd/")
            assert status.level == 0 and status.message == "healthy"
            assert status.hardware_id == f"/{component}"
            assert [(v.key, v.value) for v in status.values] == [
                ("component", component),
                ("level", "OK"),
                ("ros_node", f"/{component}"),
            ]
        assert len(attachment.gid) == 16 and attachment.sequence >= 1
        assert abs(attachment.timestamp_ns / 1e9 - arrived) < 5
        from mbd.observers.ros2.graph import read_graph

        graph = read_graph(session, 0)
        supervisor_node = graph.node("/mbd_supervisor")
        assert supervisor_node is not None and supervisor_node.announced
        assert [(p.name, p.type) for p in supervisor_node.publishers] == [
            ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        ]
        sequences = [a.sequence for _, a, _ in diagnostics.received]
        assert sequences == sorted(sequences) and len(set(a.gid for _, a, _ in diagnostics.received)) == 1

        # kill a node: diagnosed, restarted, healthy again
        mark = len(diagnostics.received)
        os.kill(before["talker"], signal.SIGKILL)
        assert wait_for(lambda: any(e.KIND is EventKind.RECOVERED for e in read_events(events)), 60)
        diagnosis = next(e for e in read_events(events) if e.KIND is EventKind.DIAGNOSIS)
        assert [list(d) for d in diagnosis.diagnoses] == [["talker"]]  # type: ignore[attr-defined]
        after = wait_for(lambda: (lambda n: n if len(n) == 4 else None)(nodes_of(supervisor.pid)), 30)
        assert after["talker"] != before["talker"] and after["laser"] == before["laser"]
        talker = diagnostics.statuses("talker")
        assert (2, "diagnosed: {talker}") in talker
        assert any(level == 1 and message.startswith("restarting") for level, message in talker)
        assert wait_for(lambda: diagnostics.statuses("talker")[-1] == (0, "healthy"), 30)
        assert {level for level, _ in diagnostics.statuses("laser", mark)} == {0}  # the others stay OK

        # hang a node (alive, publishes nothing): diagnosed and restarted
        recovered = len([e for e in read_events(events) if e.KIND is EventKind.RECOVERED])
        os.kill(after["laser"], signal.SIGUSR1)
        assert wait_for(lambda: len([e for e in read_events(events) if e.KIND is EventKind.RECOVERED]) > recovered, 60)
        diagnoses = [e for e in read_events(events) if e.KIND is EventKind.DIAGNOSIS]
        assert [list(d) for d in diagnoses[-1].diagnoses] == [["laser"]]  # type: ignore[attr-defined]
        assert (2, "diagnosed: {laser}") in diagnostics.statuses("laser")
        last = wait_for(lambda: (lambda n: n if len(n) == 4 else None)(nodes_of(supervisor.pid)), 30)
        assert last["laser"] != after["laser"]
    finally:
        supervisor.send_signal(signal.SIGTERM)
        out, err = supervisor.communicate(timeout=60)
        session.close()
        robot.close()
    assert supervisor.returncode == 0, err
