"""The cost of counting one stack's processes: a cold scan of the process table that reads each
process's environment (the stack id) against one that reads only names and command lines (the
host-wide scan it replaced), and a warm count with a stack scope against one without."""

from __future__ import annotations

import os
from typing import Any

import pytest

import mbd.observers.processes as processes
from mbd.observers.processes import ProcessObserver, ProcessTable, StackScope
from mbd.repair.stack import new_identity
from tests.observers.observer_helpers import declaration, robot_model

COLD = "process table: one cold scan of every process"
WARM = "process observer: one warm count"


def _cold_scan() -> int:
    return len(ProcessTable(max_age=0.0)._scan())


@pytest.mark.benchmark(group=COLD)
def test_bench_cold_scan_reading_the_stack_id(benchmark: Any, record_result: Any) -> None:
    found = benchmark(_cold_scan)
    print(f"\n{found} processes, load average {os.getloadavg()}")
    record_result(COLD, "ours", benchmark)


@pytest.mark.benchmark(group=COLD)
def test_bench_baseline_cold_scan_of_names_and_command_lines(
    benchmark: Any, record_result: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(processes, "_stack_of", lambda process: None)
    benchmark(_cold_scan)
    print(f"\nload average {os.getloadavg()}")
    record_result(COLD, "baseline", benchmark)


def _observer(scoped: bool) -> ProcessObserver:
    model = robot_model(declaration("processes", component="MO", pattern="python", count="1"))
    observer = ProcessObserver(model.observers[0], model)
    if scoped:
        observer.use_stack(StackScope(new_identity().stack_id, frozenset({os.getpid()})))
    return observer


@pytest.mark.benchmark(group=WARM)
def test_bench_warm_count_of_one_stack(benchmark: Any, record_result: Any) -> None:
    observer = _observer(True)
    benchmark(observer.scan)
    print(f"\nload average {os.getloadavg()}")
    record_result(WARM, "ours", benchmark)


@pytest.mark.benchmark(group=WARM)
def test_bench_baseline_warm_count_of_the_whole_host(benchmark: Any, record_result: Any) -> None:
    observer = _observer(False)
    benchmark(observer.scan)
    print(f"\nload average {os.getloadavg()}")
    record_result(WARM, "baseline", benchmark)
