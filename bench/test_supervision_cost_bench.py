"""What supervising the idle robot stack costs: with supervision against without, alternating.

Numbers, not timed tests.  Each run starts a fresh stack (the launcher here, its hub,
the simulator, the services), lets it settle and measures over ``MBD_COST_SECONDS``
(60) seconds, in turns of three modes, ``MBD_COST_RUNS`` (5) rounds:

- ``none``: the stack alone (its hub hosts the observer agent, which stays dormant
  until a supervisor attaches);
- ``agent``: plus ``mbd supervise --observers robot-stack``: the observers run in the
  hub, the supervisor receives their changes;
- ``here``: plus ``mbd supervise --observers robot-stack-here``: the observers run in
  the supervisor's process (the path of a stack that is not ours).

Per run: the CPU of the stack's processes and of the supervisor (psutil, % of one
core), the whole machine's busy CPU (``/proc/stat``, noisy when other work runs), the
supervisor's RSS, and the load average.  The overhead of a mode is the median over
rounds of (stack + supervisor in that mode) minus (stack alone) in the same round.

``MBD_COST_LOAD=1`` adds the experiment under load: two CPU spinners (one at nice 19,
one at normal priority, each bounded to ``MBD_COST_LOAD_SECONDS``) while the seed's
four faults are injected ``MBD_BENCH_RUNS`` times (fault to healthy, median).
``MBD_COST_SOAK`` seconds (0: off) watches the supervisor's RSS on the idle stack.

Run: ``pytest bench/test_supervision_cost_bench.py -s``.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack, start_stack
from mbd.robot.transport import open_client
from mbd.supervision.remote import supervisor_healthy

SECONDS = float(os.environ.get("MBD_COST_SECONDS", "60"))
RUNS = int(os.environ.get("MBD_COST_RUNS", "5"))
SETTLE = float(os.environ.get("MBD_COST_SETTLE", "8"))
LOAD = os.environ.get("MBD_COST_LOAD") == "1"
LOAD_SECONDS = float(os.environ.get("MBD_COST_LOAD_SECONDS", "900"))
SOAK = float(os.environ.get("MBD_COST_SOAK", "0"))
#: The spinners' niceness under load: one low-priority and one normal by default, ``0,0`` both normal.
LOAD_NICE = tuple(int(n) for n in os.environ.get("MBD_COST_LOAD_NICE", "19,0").split(","))
MODES = ("none", "agent", "here")
SOURCES = {"agent": "robot-stack", "here": "robot-stack-here"}


def _cpu(process: psutil.Process) -> float:
    try:
        times = process.cpu_times()
        return float(times.user + times.system + times.children_user + times.children_system)
    except psutil.Error:
        return 0.0


def _own_cpu(process: psutil.Process) -> float:
    try:
        times = process.cpu_times()
        return float(times.user + times.system)
    except psutil.Error:
        return 0.0


def _machine_busy() -> float:
    times = psutil.cpu_times()
    return float(times.user + times.nice + times.system + times.irq + times.softirq + getattr(times, "steal", 0.0))


def start_supervisor(stack: Stack, folder: Path, source: str, model: Path = DEFAULT_MODEL) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(model),
            "--connect",
            stack.endpoint,
            "--observers",
            source,
            "--events",
            str(folder / f"events-{source}.jsonl"),
            "--history",
            str(folder / f"history-{source}.json"),
            "--format",
            "json",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ),
        start_new_session=True,
    )


def stop_supervisor(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def one_run(mode: str, folder: Path) -> dict[str, float]:
    """One fresh stack, with the mode's supervision, measured over SECONDS."""
    stack = start_stack(DEFAULT_MODEL, log_dir=folder)
    supervisor = None
    try:
        if mode != "none":
            supervisor = start_supervisor(stack, folder, SOURCES[mode])
            session = open_client(stack.endpoint, role="operator")
            try:
                end = time.monotonic() + 120
                while time.monotonic() < end and not supervisor_healthy(session):
                    time.sleep(0.2)
            finally:
                session.close()  # type: ignore[no-untyped-call]
        time.sleep(SETTLE)
        me = psutil.Process(os.getpid())
        stack_procs = [me] + [p for p in me.children(recursive=True) if supervisor is None or p.pid != supervisor.pid]
        sup_proc = psutil.Process(supervisor.pid) if supervisor is not None else None
        before = {p.pid: _own_cpu(p) for p in stack_procs}
        sup_before = _own_cpu(sup_proc) if sup_proc is not None else 0.0
        machine_before = _machine_busy()
        began = time.monotonic()
        time.sleep(SECONDS)
        wall = time.monotonic() - began
        stack_cpu = sum(_own_cpu(p) - before[p.pid] for p in stack_procs)
        sup_cpu = (_own_cpu(sup_proc) - sup_before) if sup_proc is not None else 0.0
        machine = _machine_busy() - machine_before
        row = {
            "stack": 100.0 * stack_cpu / wall,
            "supervisor": 100.0 * sup_cpu / wall,
            "machine": 100.0 * machine / wall,
            "rss": (sup_proc.memory_info().rss / 2**20) if sup_proc is not None else 0.0,
            "load": os.getloadavg()[0],
        }
        row["total"] = row["stack"] + row["supervisor"]
        row["launcher"] = 100.0 * (_own_cpu(me) - before[me.pid]) / wall  # this process holds the launcher
        if stack.router is not None and stack.router.process is not None:
            row["hub"] = (
                100.0
                * (_own_cpu(psutil.Process(stack.router.process.pid)) - before.get(stack.router.process.pid, 0.0))
                / wall
            )
        return row
    finally:
        if supervisor is not None:
            stop_supervisor(supervisor)
        stack.stop()


@pytest.mark.timeout(7200)
def test_bench_supervision_overhead_with_against_without(tmp_path: Path, benchmark: Any) -> None:
    rows: dict[str, list[dict[str, float]]] = {m: [] for m in MODES}

    def measure() -> None:
        for index in range(RUNS):
            for mode in MODES if index % 2 == 0 else tuple(reversed(MODES)):
                folder = tmp_path / f"{mode}{index}"
                folder.mkdir()
                rows[mode].append(one_run(mode, folder))
                print(
                    f"round {index} {mode:5s} " + " ".join(f"{k} {v:.2f}" for k, v in rows[mode][-1].items()),
                    flush=True,
                )

    benchmark.pedantic(measure, rounds=1, iterations=1)
    lines = [
        f"supervision overhead on the idle stack, {RUNS} alternating rounds of {SECONDS:g} s "
        f"(% of one core; median over rounds)"
    ]
    for mode in ("agent", "here"):
        if not rows[mode] or not rows["none"]:
            continue
        pairs = list(zip(rows[mode], rows["none"]))
        overhead = statistics.median(a["total"] - b["total"] for a, b in pairs)
        machine = statistics.median(a["machine"] - b["machine"] for a, b in pairs)
        alone = statistics.median(a["supervisor"] for a in rows[mode])
        hub = statistics.median(a.get("hub", 0.0) - b.get("hub", 0.0) for a, b in pairs)
        launcher = statistics.median(a.get("launcher", 0.0) - b.get("launcher", 0.0) for a, b in pairs)
        services = statistics.median(
            (a["stack"] - a.get("hub", 0.0) - a.get("launcher", 0.0))
            - (b["stack"] - b.get("hub", 0.0) - b.get("launcher", 0.0))
            for a, b in pairs
        )
        rss = statistics.median(a["rss"] for a in rows[mode])
        loads = [r["load"] for r in rows[mode] + rows["none"]]
        lines.append(
            f"{mode:5s}: overhead {overhead:.2f} % (stack processes + supervisor, minus the stack alone); "
            f"supervisor alone {alone:.2f} %; hub's extra {hub:+.2f} %; whole machine's difference "
            f"{machine:+.2f} %; supervisor RSS {rss:.1f} MB; load {min(loads):.1f}-{max(loads):.1f}"
        )
        # the processes supervision adds work to, one by one: the services do the same work either
        # way, and their run-to-run spread (a few % of a core) would otherwise swamp a 1 % figure
        lines.append(
            f"{mode:5s}: by process: supervisor {alone:.2f} % + hub {hub:+.2f} % + launcher {launcher:+.2f} % "
            f"= {alone + hub + launcher:.2f} % (the services' own difference, noise: {services:+.2f} %)"
        )
    lines.append(
        f"stack alone: {statistics.median(r['total'] for r in rows['none']):.2f} % "
        f"(hub {statistics.median(r.get('hub', 0.0) for r in rows['none']):.2f} %)"
    )
    benchmark.extra_info["table"] = lines
    benchmark.extra_info["rows"] = rows
    print("\n" + "\n".join(lines))


@pytest.mark.timeout(7200)
@pytest.mark.skipif(SOAK <= 0, reason="MBD_COST_SOAK=seconds runs the soak")
def test_bench_supervisor_memory_on_the_idle_stack_over_time(tmp_path: Path, benchmark: Any) -> None:
    samples: list[tuple[float, float, float]] = []

    def measure() -> None:
        stack = start_stack(DEFAULT_MODEL, log_dir=tmp_path)
        supervisor = start_supervisor(stack, tmp_path, "robot-stack")
        try:
            process = psutil.Process(supervisor.pid)
            began = time.monotonic()
            cpu = _own_cpu(process)
            while time.monotonic() - began < SOAK:
                time.sleep(min(60.0, SOAK / 10))
                now_cpu = _own_cpu(process)
                samples.append(
                    (
                        time.monotonic() - began,
                        process.memory_info().rss / 2**20,
                        100.0 * (now_cpu - cpu) / min(60.0, SOAK / 10),
                    )
                )
                cpu = now_cpu
                print(
                    f"soak {samples[-1][0]:7.0f} s  RSS {samples[-1][1]:.1f} MB  CPU {samples[-1][2]:.2f} %  "
                    f"load {os.getloadavg()[0]:.1f}",
                    flush=True,
                )
        finally:
            stop_supervisor(supervisor)
            stack.stop()

    benchmark.pedantic(measure, rounds=1, iterations=1)
    benchmark.extra_info["samples"] = samples


def spinner(seconds: float, nice: int) -> subprocess.Popen[bytes]:
    """A bounded CPU load: one process spinning for ``seconds`` at niceness ``nice``."""
    code = f"import os, time\nos.nice({nice})\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end:\n    pass\n"
    return subprocess.Popen([sys.executable, "-c", code], start_new_session=True)


@pytest.mark.timeout(7200)
@pytest.mark.skipif(not LOAD, reason="MBD_COST_LOAD=1 runs the experiment under load")
def test_bench_fault_to_healthy_under_a_bounded_cpu_load(tmp_path: Path, benchmark: Any) -> None:
    from test_supervisor_bench import EXPERIMENTS, Supervisor, health, one_fault, unbudgeted_model
    from test_supervisor_bench import RUNS as FAULT_RUNS

    model = unbudgeted_model(tmp_path)
    results: dict[str, list[dict[str, Any]]] = {}
    loads: list[float] = []
    spinners = [spinner(LOAD_SECONDS, nice) for nice in LOAD_NICE]  # both cores kept busy
    try:
        stack = start_stack(model, log_dir=tmp_path)
        session = open_client(stack.endpoint, role="operator")
        sup = Supervisor(model, stack, tmp_path, "auto")
        try:

            def measure() -> None:
                end = time.monotonic() + 120
                while time.monotonic() < end and not health(session):
                    time.sleep(0.2)
                for _ in range(FAULT_RUNS):
                    for kind, target, *_rest in EXPERIMENTS:
                        outcome = one_fault(sup, session, kind, target)
                        outcome["load"] = os.getloadavg()[0]
                        loads.append(outcome["load"])
                        results.setdefault(f"{kind} {target}", []).append(outcome)
                        print(
                            f"{kind} {target}: to healthy {outcome['fault_to_healthy']:.2f} s, to diagnosis "
                            f"{outcome['fault_to_diagnosis']} s, load {outcome['load']:.1f}",
                            flush=True,
                        )
                        end = time.monotonic() + 30
                        while time.monotonic() < end and not health(session):
                            time.sleep(0.2)

            benchmark.pedantic(measure, rounds=1, iterations=1)
        finally:
            sup.stop()
            session.close()  # type: ignore[no-untyped-call]
            stack.stop()
    finally:
        for process in spinners:
            process.kill()
            process.wait()
    lines = [
        f"under {len(LOAD_NICE)} spinners (nice {' and '.join(map(str, LOAD_NICE))}), {FAULT_RUNS} run(s) each, load {min(loads, default=0):.1f}-"
        f"{max(loads, default=0):.1f}: fault to healthy / fault to diagnosis, median"
    ]
    for name, runs in results.items():
        diagnosed = [r["fault_to_diagnosis"] for r in runs if r["fault_to_diagnosis"] is not None]
        lines.append(
            f"{name:14s} {statistics.median(r['fault_to_healthy'] for r in runs):6.2f} s / "
            f"{statistics.median(diagnosed) if diagnosed else float('nan'):5.2f} s  "
            f"healthy {sum(1 for r in runs if r['healthy'])}/{len(runs)}"
        )
    benchmark.extra_info["table"] = lines
    print("\n" + "\n".join(lines))
