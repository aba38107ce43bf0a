"""The launcher's ``statuses()``: what every ``status {}`` request and the process-count publisher pay.

Eleven real components (the robot stack's count), each a process with one child, run by
:class:`~mbd.repair.LocalProcessControl`.  ``statuses()`` reads the process table once
(``/proc/PID/stat``: parent and process group) for all of them; the baseline is the
former scan, two ``psutil`` recursive child searches (each a pass over the whole process
table) and a process-group pass per component.  Run:
``pytest bench/test_launcher_status_bench.py --benchmark-group-by=group``.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Iterator

import psutil
import pytest

from mbd.repair import LaunchSpec, LocalProcessControl

PARENT = (
    sys.executable,
    "-c",
    "import subprocess, sys, signal; "
    "subprocess.Popen([sys.executable, '-c', 'import signal; signal.pause()']); signal.pause()",
)


@pytest.fixture(scope="module")
def control() -> Iterator[LocalProcessControl]:
    specs = [LaunchSpec(f"C{i}", PARENT, processes=2) for i in range(11)]
    running = LocalProcessControl(specs)
    for spec in specs:
        running.start(spec.component)
    end = time.monotonic() + 30
    while any(len(s.pids) < 2 for s in running.statuses()) and time.monotonic() < end:
        time.sleep(0.2)
    try:
        yield running
    finally:
        for spec in specs:
            running.stop(spec.component)


def former_scan(mains: list[int]) -> list[list[int]]:
    """Per component: the main process's descendants, its process group, their descendants."""
    out = []
    for main in mains:
        found = {main: psutil.Process(main)}
        for child in found[main].children(recursive=True):
            found[child.pid] = child
        for pid in psutil.pids():
            try:
                if pid not in found and os.getpgid(pid) == main:
                    found[pid] = psutil.Process(pid)
            except (ProcessLookupError, PermissionError, psutil.NoSuchProcess):
                continue
        for proc in list(found.values()):
            for child in proc.children(recursive=True):
                found.setdefault(child.pid, child)
        out.append(sorted(found))
    return out


@pytest.mark.benchmark(group="launcher-statuses-11")
def test_statuses_of_eleven_components_one_pass(
    benchmark: Any, control: LocalProcessControl, record_result: Any
) -> None:
    statuses = benchmark(control.statuses)
    assert [len(s.pids) for s in statuses] == [2] * 11
    record_result("launcher-statuses-11", "ours", benchmark)


@pytest.mark.benchmark(group="launcher-statuses-11")
def test_statuses_of_eleven_components_former_scan_baseline(
    benchmark: Any, control: LocalProcessControl, record_result: Any
) -> None:
    mains = [min(s.pids) for s in control.statuses()]
    found = benchmark(former_scan, mains)
    assert [len(f) for f in found] == [2] * 11
    record_result("launcher-statuses-11", "baseline", benchmark)
