"""The process table on real child processes: restarts, stopped processes, counts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from mbd.repair.launch import LaunchSpec
from mbd.robot.campaign.table import ProcessTable, changed

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

SLEEP = "import time; time.sleep(60)"


def spawn(tag: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", SLEEP, tag], start_new_session=True)


def test_the_table_sees_a_restarted_child_a_stopped_one_and_one_too_many() -> None:
    specs = [
        LaunchSpec("A", (sys.executable, "-c", SLEEP, "campaign-a")),
        LaunchSpec("B", (sys.executable, "-c", SLEEP, "campaign-b")),
    ]
    table = ProcessTable(os.getpid(), specs)
    running = [spawn("campaign-a"), spawn("campaign-b")]
    try:
        time.sleep(0.3)
        before = table.snapshot()
        assert {n: len(p) for n, p in before.items()} == {"A": 1, "B": 1}
        assert table.problems(before) == []
        running[0].kill()
        running[0].wait()
        running[0] = spawn("campaign-a")
        os.kill(running[1].pid, signal.SIGSTOP)
        time.sleep(0.3)
        after = table.snapshot()
        assert changed(before, after) == {"A"}
        assert table.problems(after) == ["B has a stopped process"]
        os.kill(running[1].pid, signal.SIGCONT)
        running.append(spawn("campaign-b"))
        time.sleep(0.3)
        third = table.snapshot()
        assert changed(after, third) == {"B"}
        assert table.problems(third) == ["B runs 2 process(es), 1 expected"]
    finally:
        for process in running:
            process.kill()
            process.wait()
    assert table.problems(table.snapshot()) == ["A runs 0 process(es), 1 expected", "B runs 0 process(es), 1 expected"]
