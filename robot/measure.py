"""Resource figures of the idle robot stack: CPU and memory of every process, measured with psutil.

``python -m mbd.robot.measure [--seconds S] [--warmup S] [--format text|json]`` starts
the stack on a free loopback endpoint, lets it run ``warmup`` seconds, then
measures each process's CPU time over ``seconds`` seconds (percent of one
core) and its resident memory (RSS, and USS where the platform has it) at the
end, and stops the stack.  "Idle" means running as usual (the robot plays: its planner goes for the ball)
with nobody watching it; the launcher process (the hub) is counted too.

``python -m mbd.robot.measure --soak --seconds 40`` instead watches a healthy stack
with the model's own observers and diagnoses every 0.1 s: no software
observation should ever be false, and the observations should be inconsistent
only in short runs while the robot starts or stops moving.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import psutil

from mbd.health import failed_software_observations
from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

__all__ = ["measure", "soak", "main"]


def _cpu_seconds(proc: psutil.Process) -> float:
    times = proc.cpu_times()
    return float(times.user + times.system)


def measure(seconds: float = 10.0, warmup: float = 3.0, model: str = str(DEFAULT_MODEL)) -> dict[str, Any]:
    """Run the stack and return per-process and total CPU percent and memory (MiB)."""
    stack = Stack(model, endpoint=free_endpoint())
    stack.start()
    try:
        time.sleep(warmup)
        procs: dict[str, psutil.Process] = {"launcher": psutil.Process(os.getpid())}
        if stack.sim is not None:
            procs["sim"] = psutil.Process(stack.sim.pid)
        assert stack.control is not None
        for component in stack.order:
            for pid in stack.control.status(component).pids:
                procs[component] = psutil.Process(pid)
        start = {name: _cpu_seconds(p) for name, p in procs.items()}
        began = time.monotonic()
        time.sleep(seconds)
        elapsed = time.monotonic() - began
        rows: dict[str, dict[str, float]] = {}
        for name, proc in procs.items():
            cpu = 100.0 * (_cpu_seconds(proc) - start[name]) / elapsed
            info = proc.memory_full_info()
            rows[name] = {
                "cpu_percent": round(cpu, 2),
                "rss_mb": round(info.rss / 2**20, 1),
                "uss_mb": round(getattr(info, "uss", info.rss) / 2**20, 1),
            }
        total = {
            key: round(sum(r[key] for r in rows.values()), 1 if key != "cpu_percent" else 2)
            for key in ("cpu_percent", "rss_mb", "uss_mb")
        }
        return {
            "seconds": round(elapsed, 2),
            "processes": rows,
            "total": total,
            "cores": psutil.cpu_count(),
            "python": sys.version.split()[0],
        }
    finally:
        stack.stop()


def soak(seconds: float = 40.0, model: str = str(DEFAULT_MODEL)) -> dict[str, Any]:
    """Watch a healthy stack with the model's observers; diagnose every 0.1 s.

    Returns how often each ``correct(...)``/``correct_processes(...)`` atom was false
    and the lengths (in samples) of the runs where the observations were inconsistent.
    """
    import threading

    import mbd
    from mbd.models.reader import load_model
    from mbd.observers.monitor import Monitor
    from mbd.observers.session import open_session
    from mbd.robot.predictions import observers_for_stack

    loaded = load_model(model)
    diagnoser = mbd.Diagnoser(loaded)
    with Stack(model, endpoint=free_endpoint()) as stack:
        session = open_session(connect=[stack.endpoint])
        monitor = Monitor(observers_for_stack(loaded, stack.local_endpoint), tick=0.02)
        monitor.setup(session)
        stop = threading.Event()
        thread = threading.Thread(target=monitor.run, kwargs={"stop": stop}, daemon=True)
        thread.start()
        false_counts: dict[str, int] = {}
        runs: list[int] = []
        current = samples = 0
        try:
            time.sleep(2.0)
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                values = dict(monitor.values)
                for atom in failed_software_observations(diagnoser.theory, values):
                    false_counts[atom] = false_counts.get(atom, 0) + 1
                result = diagnoser.diagnose({a: v for a, v in values.items() if v is not None})
                samples += 1
                if not result.consistent:
                    current += 1
                elif current:
                    runs.append(current)
                    current = 0
                time.sleep(0.1)
        finally:
            stop.set()
            thread.join(timeout=5)
            monitor.shutdown()
            session.close()
    if current:
        runs.append(current)
    return {"samples": samples, "false_software_atoms": false_counts, "inconsistent_runs": runs}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mbd.robot.measure", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--warmup", type=float, default=3.0)
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.add_argument("--soak", action="store_true", help="watch a healthy stack for --seconds instead")
    args = parser.parse_args(argv)
    if args.soak:
        print(json.dumps(soak(args.seconds)))
        return 0
    figures = measure(args.seconds, args.warmup)
    if args.format == "json":
        print(json.dumps(figures, indent=2))
        return 0
    print(f"idle stack over {figures['seconds']} s ({figures['cores']} cores, Python {figures['python']})")
    print(f"{'process':10} {'CPU %':>7} {'RSS MiB':>8} {'USS MiB':>8}")
    for name, row in {**figures["processes"], "total": figures["total"]}.items():
        print(f"{name:10} {row['cpu_percent']:7.2f} {row['rss_mb']:8.1f} {row['uss_mb']:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
