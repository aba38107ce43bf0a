"""Cost of observing: 100 observers fed 1,000 events per second in total.

The budget is 2 % of one core.  One "second" is simulated on a fake clock:
100 ticks of 10 ms (the monitor's default tick); at every tick 10 events are
enqueued (what the Zenoh callbacks do) round-robin into the observers, then the
monitor drains and evaluates all 100 observers and collects the changes.  The CPU
time of that second (``time.process_time``) is the figure; the benchmark's own
timing is wall time of the same work.

Baseline in the same run: the same 1,000 events only moved through a queue like
an observer's inbox (a deque of ``(at, kind, payload)``: append, then drain at
every tick), with no observer evaluated: the floor cost of getting events to the
owner's loop.

Live, in the same run: a child process publishes 1,000 samples/s over 100 keys on
loopback Zenoh; the CPU of this whole process (Zenoh's threads included) per
second, with the monitor of 100 periodic observers at its 10 ms tick, against a
baseline of 100 subscribers that only count.

Run: ``pytest bench/test_observers_bench.py --benchmark-only -s``.
"""

from __future__ import annotations

import subprocess
import sys
import time
import uuid
from collections import deque
from pathlib import Path
from typing import Any, Callable

import pytest

from mbd.models.model import Connection, Declaration, Location, Model
from mbd.observers.monitor import Monitor
from mbd.observers.observer import Observer
from mbd.observers.session import free_endpoint, open_session
from mbd.testing import MockClock

__all__: list[str] = []

GROUP = "observers: 100 observers, 1000 events/s"
LIVE_GROUP = "observers live: 100 keys, 1000 samples/s"
TICKS_PER_SECOND = 100
EVENTS_PER_SECOND = 1000
OBSERVERS = 100


def _model() -> Model:
    """100 observers: 40 periodic, 20 calls, 20 value, 10 conditional, 10 liveliness."""
    connections: dict[str, Connection] = {}
    declarations: list[Declaration] = []

    def add(kind: str, **attributes: str) -> None:
        line = len(declarations) + 1
        attrs = {"kind": kind, "grace-ms": "0"}
        attrs.update({k.replace("_", "-"): v for k, v in attributes.items()})
        declarations.append(Declaration("observer", attrs, location=Location("bench.xml", line)))

    for i in range(60):
        connections[f"e{i}"] = Connection(f"e{i}", key=f"bench/e{i}")
    for i in range(40):
        add("periodic", connection=f"e{i}", period_ms="100")
    for i in range(40, 60):
        add("calls", connection=f"e{i}", period_ms="100")
    for i in range(20):
        add("value", connection=f"e{i}", atom=f"obs_move(v{i})", field="speed", threshold="0.5", hysteresis="0.1")
    for i in range(10):
        add("conditional", connection=f"e{i}", after=f"e{i + 10}", within_ms="100")
    for i in range(10):
        add("liveliness", connection=f"e{i}", token=f"bench/alive/{i}")
    return Model(name="bench", source="bench.xml", connections=connections, observers=declarations)


def _feeders(observers: list[Observer]) -> list[Callable[[float, int], None]]:
    """One event source per observer that takes events (liveliness gets token churn)."""
    feeders: list[Callable[[float, int], None]] = []
    for observer in observers:
        notify = observer.notify
        if observer.kind == "value":
            feeders.append(
                lambda at, n, notify=notify: notify("sample", b'{"speed": %.2f}' % (0.45 + 0.1 * (n % 3)), at)
            )
        elif observer.kind == "conditional":
            feeders.append(lambda at, n, notify=notify: notify("trigger" if n % 2 == 0 else "response", None, at))
        elif observer.kind == "liveliness":
            feeders.append(lambda at, n, notify=notify: notify("alive" if n % 4 else "gone", "bench/alive/x", at))
        else:
            feeders.append(lambda at, n, notify=notify: notify("sample", None, at))
    return feeders


def prepared_monitor() -> tuple[tuple[Monitor, MockClock, list[Callable[[float, int], None]]], dict[str, object]]:
    """A set-up monitor of the 100 observers, its fake clock and its event sources."""
    clock = MockClock(0.0)
    monitor = Monitor(_model(), clock=clock)
    assert len(monitor.observers) == OBSERVERS
    monitor.setup(None)
    return (monitor, clock, _feeders(monitor.observers)), {}


def observe_one_second(monitor: Monitor, clock: MockClock, feeders: list[Callable[[float, int], None]]) -> float:
    """CPU seconds to enqueue 1,000 events and evaluate 100 observers at 100 ticks."""
    per_tick = EVENTS_PER_SECOND // TICKS_PER_SECOND
    sent = 0
    start = time.process_time()
    for tick in range(TICKS_PER_SECOND):
        clock.now = tick / TICKS_PER_SECOND
        for _ in range(per_tick):
            feeders[sent % OBSERVERS](clock.now, sent // OBSERVERS)
            sent += 1
        monitor.step(clock.now)
    used = time.process_time() - start
    monitor.shutdown()
    assert sent == EVENTS_PER_SECOND
    return used


def move_events_one_second() -> float:
    """The baseline: the same events through an inbox-like deque, nothing evaluated."""
    events: deque[tuple[float, str, Any]] = deque()
    per_tick = EVENTS_PER_SECOND // TICKS_PER_SECOND
    drained = 0
    start = time.process_time()
    for _tick in range(TICKS_PER_SECOND):
        for _n in range(per_tick):
            events.append((0.0, "sample", b""))
        while events:
            events.popleft()
            drained += 1
    used = time.process_time() - start
    assert drained == EVENTS_PER_SECOND
    return used


def _report(benchmark: Any, name: str, measure: Callable[..., float], setup: Callable[[], Any] | None = None) -> None:
    samples: list[float] = []
    if setup is None:
        benchmark.pedantic(lambda: samples.append(measure()), rounds=20, iterations=1, warmup_rounds=2)
    else:
        benchmark.pedantic(lambda *args: samples.append(measure(*args)), setup=setup, rounds=20, warmup_rounds=2)
    samples.sort()
    median = samples[len(samples) // 2]
    benchmark.extra_info["cpu_seconds_per_second_median"] = median
    benchmark.extra_info["cpu_percent_of_one_core"] = round(100 * median, 3)
    print(f"\n{name}: {100 * median:.2f} % of one core (median CPU time per simulated second)")


@pytest.mark.benchmark(group="observers: 100 observers, 1000 events/s")
def test_bench_monitor_evaluating_100_observers(benchmark: Any, record_result: Any) -> None:
    _report(benchmark, "monitor, 100 observers", observe_one_second, prepared_monitor)
    record_result(GROUP, "ours", benchmark)


@pytest.mark.benchmark(group="observers: 100 observers, 1000 events/s")
def test_bench_baseline_moving_the_events_only(benchmark: Any, record_result: Any) -> None:
    _report(benchmark, "baseline, inbox queue only", move_events_one_second)
    record_result(GROUP, "baseline", benchmark)


LIVE_SECONDS = 3.0
CHILDREN = Path(__file__).resolve().parent.parent / "tests" / "observers" / "observer_children.py"


def _live(with_monitor: bool) -> tuple[float, float]:
    """Process CPU per second (all threads, Zenoh's included) while a child publishes
    1,000 samples/s over 100 keys on loopback: with the monitor of 100 periodic
    observers at its 10 ms tick, or (baseline) with 100 subscribers that only count.
    Returns (process CPU, CPU of the monitor's loop thread), each per second."""
    endpoint = free_endpoint()
    session = open_session(listen=[endpoint])
    prefix = f"bench/{uuid.uuid4().hex}"
    child = subprocess.Popen(
        [sys.executable, str(CHILDREN), "flood", endpoint, prefix, "100", str(EVENTS_PER_SECOND)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        counts = [0]
        if with_monitor:
            declarations = [
                Declaration(
                    "observer",
                    {
                        "kind": "periodic",
                        "connection": f"e{i}",
                        "key": f"{prefix}/{i}",
                        "period-ms": "500",
                        "grace-ms": "0",
                    },
                    location=Location("bench.xml", i + 1),
                )
                for i in range(OBSERVERS)
            ]
            model = Model(
                name="live",
                source="bench.xml",
                connections={f"e{i}": Connection(f"e{i}") for i in range(OBSERVERS)},
                observers=declarations,
            )
            monitor = Monitor(model)
            monitor.setup(session)
            monitor.run(1.0)  # warm up: the link is up and samples flow
            start, loop_start = time.process_time(), time.thread_time()
            monitor.run(LIVE_SECONDS)
            used, loop = time.process_time() - start, time.thread_time() - loop_start
            received = sum(o.count for o in monitor.observers)  # type: ignore[attr-defined]
            monitor.shutdown()
        else:

            def count(sample: object) -> None:
                counts[0] += 1

            subscribers = [session.declare_subscriber(f"{prefix}/{i}", count) for i in range(OBSERVERS)]
            time.sleep(1.0)
            start = time.process_time()
            time.sleep(LIVE_SECONDS)
            used, loop = time.process_time() - start, 0.0
            received = counts[0]
            for subscriber in subscribers:
                subscriber.undeclare()
        assert received > 0
        return used / LIVE_SECONDS, loop / LIVE_SECONDS
    finally:
        child.kill()
        child.wait(timeout=10)
        if child.stdout is not None:
            child.stdout.close()
        session.close()


@pytest.mark.benchmark(group="observers live: 100 keys, 1000 samples/s on loopback Zenoh")
def test_bench_live_monitor_over_zenoh(benchmark: Any, record_result: Any) -> None:
    used: list[tuple[float, float]] = []
    benchmark.pedantic(lambda: used.append(_live(True)), rounds=1, iterations=1)
    process, loop = used[0]
    benchmark.extra_info["cpu_percent_of_one_core"] = round(100 * process, 3)
    benchmark.extra_info["loop_thread_cpu_percent_of_one_core"] = round(100 * loop, 3)
    print(
        f"\nlive monitor, 100 periodic observers: {100 * process:.2f} % of one core"
        f" (process), {100 * loop:.2f} % (the monitor's loop thread)"
    )
    record_result(LIVE_GROUP, "ours", benchmark)


@pytest.mark.benchmark(group="observers live: 100 keys, 1000 samples/s on loopback Zenoh")
def test_bench_live_baseline_counting_subscribers(benchmark: Any, record_result: Any) -> None:
    used: list[tuple[float, float]] = []
    benchmark.pedantic(lambda: used.append(_live(False)), rounds=1, iterations=1)
    benchmark.extra_info["cpu_percent_of_one_core"] = round(100 * used[0][0], 3)
    print(f"\nlive baseline, 100 counting subscribers: {100 * used[0][0]:.2f} % of one core")
    record_result(LIVE_GROUP, "baseline", benchmark)
