"""Repair benchmarks: planning time, the cost of a crash-safe history write, a real restart.

Each group compares mbd's implementation with a plain baseline measured in the
same run (``pytest bench/test_repair_bench.py --benchmark-group-by=group``):

- ``plan-robot`` / ``plan-large``: :func:`mbd.repair.plan_repair` against a
  direct fixpoint-and-sort reading of the rules (no networkx), on the seed's
  Figure 6.4 robot and on a random 400-component dependency graph.
- ``history-append-1000``: 1,000 appends to the JSON-lines history (flock,
  one line, fsync; and without fsync) against the former history that
  rewrote the whole file atomically on every append; ``bytes_written`` in
  the extra info.
- ``restart-remote-vs-local``: one stop and start-until-ready through
  :class:`~mbd.repair.zenoh_control.ZenohProcessControl` and a launcher
  server on loopback, against the same restart on the local control.
- ``restart``: stop and start-until-ready of one real child process through
  :class:`~mbd.repair.LocalProcessControl` (process group, psutil scans),
  against bare ``subprocess.Popen`` / ``terminate`` / ``wait``.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.models.model import Component, Dependency, Model
from mbd.models.reader import load_model
from mbd.repair import LaunchSpec, LocalProcessControl, Readiness, RepairHistory, plan_repair

ROBOT = Path(__file__).resolve().parents[1] / "sam_models" / "robot.xml"
SLEEPER = (sys.executable, "-c", "import signal; signal.pause()")


def naive_plan(model: Model, diagnoses: list[list[str]]) -> tuple[list[str], list[str]]:
    """Baseline: fixpoint closure, pairwise subset removal, repeated scan for the smallest ready name."""
    deps = [(d.component, d.on, d.strength) for d in model.dependencies]
    sets = set()
    for diagnosis in diagnoses:
        members = set(diagnosis)
        changed = True
        while changed:
            changed = False
            for component, on, strength in deps:
                if strength == "strong" and on in members and component not in members:
                    members.add(component)
                    changed = True
        sets.add(frozenset(members))
    kept = sorted((sorted(s) for s in sets if not any(s < t for t in sets)), key=lambda s: (-len(s), s))
    chosen = set(kept[0]) if kept else set()
    order: list[str] = []
    while len(order) < len(chosen):
        ready = min(n for n in chosen - set(order) if all(on in order for c, on, _ in deps if c == n and on in chosen))
        order.append(ready)
    return order, list(reversed(order))


def random_model(n: int, seed: int = 4) -> Model:
    rng = random.Random(seed)
    model = Model(name="large", source="large.xml")
    names = [f"C{i:04d}" for i in range(n)]
    for name in names:
        model.components[name] = Component(name=name)
    for i, name in enumerate(names):
        for j in rng.sample(range(i), min(i, 2)):
            model.dependencies.append(Dependency(name, names[j], "strong" if rng.random() < 0.3 else "weak"))
    return model


@pytest.fixture(scope="module")
def robot() -> Model:
    return load_model(str(ROBOT))


@pytest.mark.benchmark(group="plan-robot")
def test_plan_robot_can_deadlock_with_mbd(benchmark, robot):
    plan = benchmark(plan_repair, robot, [["CAN"]])
    assert plan.start_order == ("CAN", "KI", "MO", "BE", "SO")


@pytest.mark.benchmark(group="plan-robot")
def test_plan_robot_can_deadlock_baseline(benchmark, robot):
    order, _ = benchmark(naive_plan, robot, [["CAN"]])
    assert order == ["CAN", "KI", "MO", "BE", "SO"]


@pytest.fixture(scope="module")
def large() -> tuple[Model, list[list[str]]]:
    model = random_model(400)
    rng = random.Random(7)
    return model, [[name] for name in rng.sample(sorted(model.components), 20)]


@pytest.mark.benchmark(group="plan-large")
def test_plan_large_graph_with_mbd(benchmark, large):
    model, diagnoses = large
    plan = benchmark(plan_repair, model, diagnoses)
    assert list(plan.start_order) == naive_plan(model, diagnoses)[0]


@pytest.mark.benchmark(group="plan-large")
def test_plan_large_graph_baseline(benchmark, large):
    model, diagnoses = large
    benchmark.pedantic(naive_plan, args=(model, diagnoses), rounds=3, iterations=1)


def _rewrite_whole_baseline(path: Path, appends: int) -> int:
    """The former history: every append rewrote the whole JSON file atomically; bytes written."""
    from mbd.repair.history import HistoryEntry, atomic_write_text

    entries: list[dict[str, object]] = []
    written = 0
    for i in range(appends):
        entries.append(HistoryEntry("attempt", float(i), ("BE", "MO"), "repaired", "", 0.0).to_json())
        text = json.dumps({"format": 1, "entries": entries}, indent=1) + "\n"
        atomic_write_text(path, text)
        written += len(text)
    return written


def _append(path: Path, appends: int, fsync: bool) -> int:
    history = RepairHistory(path, fsync=fsync)
    for i in range(appends):
        history.record(["BE", "MO"], float(i), "repaired")
    return path.stat().st_size


@pytest.mark.benchmark(group="history-append-1000")
def test_history_append_1000_locked_fsynced(benchmark, tmp_path):
    paths = iter(tmp_path / f"h{i}.jsonl" for i in range(1000))
    size = benchmark.pedantic(lambda: _append(next(paths), 1000, True), rounds=3, iterations=1)
    benchmark.extra_info["bytes_written"] = size


@pytest.mark.benchmark(group="history-append-1000")
def test_history_append_1000_locked_no_fsync(benchmark, tmp_path):
    paths = iter(tmp_path / f"h{i}.jsonl" for i in range(1000))
    size = benchmark.pedantic(lambda: _append(next(paths), 1000, False), rounds=3, iterations=1)
    benchmark.extra_info["bytes_written"] = size


@pytest.mark.timeout(900)
@pytest.mark.benchmark(group="history-append-1000")
def test_history_append_1000_rewrite_whole_file_before(benchmark, tmp_path):
    paths = iter(tmp_path / f"r{i}.json" for i in range(1000))
    written = benchmark.pedantic(lambda: _rewrite_whole_baseline(next(paths), 1000), rounds=1, iterations=1)
    benchmark.extra_info["bytes_written"] = written


@pytest.fixture
def zenoh_launcher():  # type: ignore[no-untyped-def]
    from mbd.observers.session import free_endpoint, open_session
    from mbd.repair.zenoh_control import ZenohProcessControl
    from mbd.repair.zenoh_server import ProcessControlServer

    endpoint = free_endpoint()
    router = open_session(listen=[endpoint])
    control = LocalProcessControl([LaunchSpec("A", SLEEPER, stop_timeout=2.0, ready=Readiness.alive(0.0))])
    server = ProcessControlServer(router, control, prefix="bench/launcher")
    client = open_session(connect=[endpoint])
    try:
        yield ZenohProcessControl(client, prefix="bench/launcher", timeout=10.0)
    finally:
        client.close()
        server.close()
        control.close()
        router.close()


@pytest.mark.benchmark(group="restart-remote-vs-local")
def test_restart_one_process_through_the_zenoh_control(benchmark, zenoh_launcher):
    import time

    remote = zenoh_launcher
    deadline = time.monotonic() + 10
    while True:  # the queryables are discovered
        try:
            remote.components()
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
    remote.start("A")
    benchmark.pedantic(_restart, args=(remote,), rounds=10, iterations=1)


def _bench_local_restart(benchmark) -> None:
    """Stop, start and wait for one process through LocalProcessControl, ten rounds."""
    with LocalProcessControl([LaunchSpec("A", SLEEPER, stop_timeout=2.0, ready=Readiness.alive(0.0))]) as control:
        control.start("A")
        benchmark.pedantic(_restart, args=(control,), rounds=10, iterations=1)


def _restart(control) -> None:
    control.stop("A")
    control.start("A")
    assert control.wait_ready("A", 10)


@pytest.mark.benchmark(group="restart-remote-vs-local")
def test_restart_one_process_local_in_the_same_run(benchmark):
    _bench_local_restart(benchmark)


@pytest.mark.benchmark(group="restart")
def test_restart_one_process_with_local_process_control(benchmark):
    _bench_local_restart(benchmark)


@pytest.mark.benchmark(group="restart")
def test_restart_one_process_bare_popen_baseline(benchmark):
    box = [subprocess.Popen(list(SLEEPER))]

    def restart() -> None:
        box[0].terminate()
        box[0].wait()
        box[0] = subprocess.Popen(list(SLEEPER))

    try:
        benchmark.pedantic(restart, rounds=10, iterations=1)
    finally:
        box[0].kill()
        box[0].wait()
