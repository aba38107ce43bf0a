"""What supervising the idle robot stack costs: with supervision against without, alternating.

Numbers, not timed tests.  Each round starts a fresh stack (the launcher here, its hub,
the simulator, the services) and measures it over ``MBD_COST_SECONDS`` (60) seconds at
a time, after ``MBD_COST_SETTLE`` (8) seconds, in turns of three modes on that same stack
(alone, supervised one way, alone again, supervised the other way, alone again), over
``MBD_COST_RUNS`` (5) rounds.  A stack's hub costs up to a percent of a core more or less
from one start to the next (what its links happened to settle on), so two different stacks
compared would measure that; a supervised run is compared with the runs alone just before
and after it on its own stack.  ``MBD_COST_PROTOCOL=fresh`` starts a new stack for every run
instead (the protocol of the first rounds).  The modes:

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
from typing import Any, Callable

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
#: ``same``: the modes in turns on one stack a round (the default); ``fresh``: a new stack for every run.
PROTOCOL = os.environ.get("MBD_COST_PROTOCOL", "same")
#: Seconds after a supervisor stops before the stack counts as alone again: the hub's agent
#: stops observing once nothing has listened for its idle time (30 s).
DORMANT = float(os.environ.get("MBD_COST_DORMANT", "35"))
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


def _thread_seconds(pid: int) -> tuple[float, float]:
    """CPU seconds of ``pid``'s Python threads and of its other (Zenoh's) threads, to the
    nanosecond (``/proc/<pid>/task/<tid>/schedstat``; psutil's figures count whole clock ticks)."""
    python = other = 0.0
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return 0.0, 0.0
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as comm, open(f"/proc/{pid}/task/{tid}/schedstat") as stat:
                name, ran = comm.read().strip(), int(stat.read().split()[0]) / 1e9
        except (OSError, ValueError, IndexError):
            continue  # a thread that ended, or a kernel without schedstat
        if name.startswith("python"):  # Python names its threads only to itself: the OS sees the program's name
            python += ran
        else:
            other += ran
    return python, other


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


def wait_healthy(stack: Stack) -> None:
    session = open_client(stack.endpoint, role="operator")
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and not supervisor_healthy(session):
            time.sleep(0.2)
    finally:
        session.close()  # type: ignore[no-untyped-call]


def measure_phase(stack: Stack, supervisor: subprocess.Popen[bytes] | None) -> dict[str, float]:
    """The CPU of the stack's processes (and of ``supervisor``) over SECONDS, after SETTLE."""
    time.sleep(SETTLE)
    me = psutil.Process(os.getpid())
    stack_procs = [me] + [p for p in me.children(recursive=True) if supervisor is None or p.pid != supervisor.pid]
    sup_proc = psutil.Process(supervisor.pid) if supervisor is not None else None
    before = {p.pid: _own_cpu(p) for p in stack_procs}
    sup_before = _own_cpu(sup_proc) if sup_proc is not None else 0.0
    hub = stack.router.process.pid if stack.router is not None and stack.router.process is not None else None
    named = {"hub": hub, "launcher": me.pid, "supervisor": supervisor.pid if supervisor is not None else None}
    split = {name: pid for name, pid in named.items() if pid is not None}
    threads_before = {name: _thread_seconds(pid) for name, pid in split.items()}
    machine_before = _machine_busy()
    row: dict[str, float] = {}
    began = time.monotonic()
    time.sleep(SECONDS)
    wall = time.monotonic() - began
    for name, (python, other) in threads_before.items():
        python_after, other_after = _thread_seconds(split[name])
        row[f"{name} python"] = 100.0 * (python_after - python) / wall
        row[f"{name} zenoh"] = 100.0 * (other_after - other) / wall
    stack_cpu = sum(_own_cpu(p) - before[p.pid] for p in stack_procs)
    sup_cpu = (_own_cpu(sup_proc) - sup_before) if sup_proc is not None else 0.0
    machine = _machine_busy() - machine_before
    row.update(
        {
            "stack": 100.0 * stack_cpu / wall,
            "supervisor": 100.0 * sup_cpu / wall,
            "machine": 100.0 * machine / wall,
            "rss": (sup_proc.memory_info().rss / 2**20) if sup_proc is not None else 0.0,
            "load": os.getloadavg()[0],
        }
    )
    row["total"] = row["stack"] + row["supervisor"]
    row["launcher"] = 100.0 * (_own_cpu(me) - before[me.pid]) / wall  # this process holds the launcher
    if hub is not None:
        row["hub"] = 100.0 * (_own_cpu(psutil.Process(hub)) - before.get(hub, 0.0)) / wall
    return row


def supervised_phase(stack: Stack, folder: Path, mode: str) -> dict[str, float]:
    """``mode``'s supervisor started on ``stack``, measured, stopped."""
    supervisor = start_supervisor(stack, folder, SOURCES[mode])
    try:
        wait_healthy(stack)
        return measure_phase(stack, supervisor)
    finally:
        stop_supervisor(supervisor)


def one_run(mode: str, folder: Path) -> dict[str, float]:
    """One fresh stack, with the mode's supervision, measured over SECONDS (``MBD_COST_PROTOCOL=fresh``)."""
    stack = start_stack(DEFAULT_MODEL, log_dir=folder)
    try:
        return measure_phase(stack, None) if mode == "none" else supervised_phase(stack, folder, mode)
    finally:
        stack.stop()


def one_round(
    index: int, folder: Path, show: Callable[[int, str, dict[str, float]], None]
) -> list[tuple[str, dict[str, float]]]:
    """One fresh stack, measured in turns on that same stack: alone, supervised with the agent,
    alone again once the agent is dormant, supervised from here (the order reversed every other
    round).  Each supervised phase is compared with the two phases alone around it (see
    :func:`overheads`): a stack's hub costs up to a percent more or less from one start to the
    next, and comparing two stacks would measure that instead of the supervision."""
    stack = start_stack(DEFAULT_MODEL, log_dir=folder)
    phases: list[tuple[str, dict[str, float]]] = []
    try:
        for mode in ("agent", "here") if index % 2 == 0 else ("here", "agent"):
            if not phases or phases[-1][0] != "none":
                if phases:
                    time.sleep(DORMANT)  # the hub's agent stops observing once nobody listens
                phases.append(("none", measure_phase(stack, None)))
                show(index, *phases[-1])
            phases.append((mode, supervised_phase(stack, folder, mode)))
            show(index, *phases[-1])
            time.sleep(DORMANT)
            phases.append(("none", measure_phase(stack, None)))
            show(index, *phases[-1])
        return phases
    finally:
        stack.stop()


@pytest.mark.timeout(7200)
def test_bench_supervision_overhead_with_against_without(tmp_path: Path, benchmark: Any) -> None:
    rows: dict[str, list[dict[str, float]]] = {m: [] for m in MODES}
    #: Each supervised run and the run alone it is compared with (the mean of the two around it on the same stack).
    compared: dict[str, list[tuple[dict[str, float], dict[str, float]]]] = {"agent": [], "here": []}

    def show(index: int, mode: str, row: dict[str, float]) -> None:
        print(f"round {index} {mode:5s} " + " ".join(f"{k} {v:.2f}" for k, v in row.items()), flush=True)

    def measure() -> None:
        for index in range(RUNS):
            if PROTOCOL == "fresh":
                for mode in MODES if index % 2 == 0 else tuple(reversed(MODES)):
                    folder = tmp_path / f"{mode}{index}"
                    folder.mkdir()
                    rows[mode].append(one_run(mode, folder))
                    show(index, mode, rows[mode][-1])
                for mode in compared:
                    compared[mode].append((rows[mode][-1], rows["none"][-1]))
                continue
            folder = tmp_path / f"round{index}"
            folder.mkdir()
            phases = one_round(index, folder, show)
            for at, (mode, row) in enumerate(phases):
                rows[mode].append(row)
                if mode != "none":
                    around = (phases[at - 1][1], phases[at + 1][1])
                    compared[mode].append((row, {k: (around[0].get(k, 0.0) + around[1].get(k, 0.0)) / 2 for k in row}))

    benchmark.pedantic(measure, rounds=1, iterations=1)
    protocol = (
        "a fresh stack for every run"
        if PROTOCOL == "fresh"
        else "on one stack a round, each supervised run against the runs alone before and after it"
    )
    lines = [
        f"supervision overhead on the idle stack, {RUNS} alternating rounds of {SECONDS:g} s, {protocol} "
        f"(% of one core; median over rounds)"
    ]
    for mode in ("agent", "here"):
        if not compared[mode]:
            continue
        pairs = compared[mode]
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
        # the same, thread by thread to the nanosecond: the hub's Python threads are its observer agent
        # (its log thread does the same either way), its other threads Zenoh's
        parts = {
            key: statistics.median(a.get(key, 0.0) - b.get(key, 0.0) for a, b in pairs)
            for key in [f"{p} {k}" for p in ("hub", "launcher", "supervisor") for k in ("python", "zenoh")]
        }
        if any(parts.values()):
            lines.append(
                f"{mode:5s}: by thread: "
                + ", ".join(f"{key} {value:+.2f} %" for key, value in parts.items())
                + f" = {sum(parts.values()):.2f} %"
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
