"""The supervisor daemon on the live stack: the seed's Section 6.5 experiments and its own cost.

Numbers, not timed tests.  One robot stack (the launcher holds the router) and, for each
stable window, a separate ``mbd supervise`` process (a Zenoh client of the stack):

- fault to healthy for the seed's four experiments (deadlocked MO, killed LASER, killed
  WM, deadlocked CAN), median of ``MBD_BENCH_RUNS`` runs each (5; 1 with
  ``MBD_BENCH_QUICK=1``), with ``--stable auto`` and ``--stable 5`` side by side, next to
  the seed's 20 s (WM) to 68 s (LASER); every diagnosis and restart set is checked
  against the seed's;
- the supervisor's CPU share and resident memory on the idle stack over
  ``MBD_BENCH_IDLE`` seconds (60; 15 quick).

The whole run stops taking new measurements after ``MBD_BENCH_BUDGET`` seconds (1500;
600 quick) and reports what it has.  The model's restart budgets are lifted for the run
(a copy of sam_models/msl.xml), since twenty restarts of MO within ten minutes would
rightly escalate.  Run: ``pytest bench/test_supervisor_bench.py -s`` (quick:
``MBD_BENCH_QUICK=1 pytest bench/test_supervisor_bench.py -s``).
"""

from __future__ import annotations

import os
import re
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import psutil
import pytest

from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack, start_stack
from mbd.robot.transport import open_client
from mbd.supervision import Diagnosis, EventKind, Recovered, Repair, RepairStarted, read_events
from mbd.supervision.remote import supervisor_healthy

QUICK = os.environ.get("MBD_BENCH_QUICK") == "1"
RUNS = int(os.environ.get("MBD_BENCH_RUNS", "1" if QUICK else "5"))
IDLE = float(os.environ.get("MBD_BENCH_IDLE", "15" if QUICK else "60"))
BUDGET = float(os.environ.get("MBD_BENCH_BUDGET", "600" if QUICK else "1500"))

#: The seed's experiments (Section 6.5): fault, expected diagnosis, restart set, the seed's time.
EXPERIMENTS = (
    ("deadlock", "MO", [["MO"]], {"MO", "BE"}, None),
    ("kill", "LASER", [["LASER"]], {"LASER", "GL", "BE"}, 68.0),
    ("kill", "WM", [["WM"]], {"WM"}, 20.0),
    ("deadlock", "CAN", [["CAN"]], {"CAN", "MO", "SO", "KI", "BE"}, None),
)
WINDOWS = ("auto", "5")


def unbudgeted_model(folder: Path) -> Path:
    text = DEFAULT_MODEL.read_text(encoding="utf-8")
    text = re.sub(r'<budget ([^>]*)restarts="\d+"', r'<budget \1restarts="100000"', text)
    target = folder / "msl.xml"
    target.write_text(text, encoding="utf-8")
    return target


def wait_for(check: Callable[[], Any], seconds: float) -> Any:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = check()
        if value:
            return value
        time.sleep(0.05)
    return None


health = supervisor_healthy  # the supervisor's own verdict on robot/supervisor/health


class Supervisor:
    """One ``mbd supervise`` process on the stack."""

    def __init__(self, model: Path, stack: Stack, folder: Path, stable: str) -> None:
        self.events = folder / f"events-{stable}.jsonl"
        env = dict(os.environ)  # the same state folder as the stack: its credentials
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mbd",
                "supervise",
                str(model),
                "--connect",
                stack.endpoint,
                "--observers",
                "robot-stack",
                "--events",
                str(self.events),
                "--history",
                str(folder / f"history-{stable}.json"),
                "--stable",
                stable,
                "--format",
                "json",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )

    def read(self) -> list[Any]:
        return read_events(self.events) if self.events.exists() else []

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def one_fault(sup: Supervisor, session: Any, kind: str, target: str) -> dict[str, Any]:
    """Inject, wait for the repair and a healthy stack; the diagnosis, restart set and times."""
    before = len(sup.read())
    injected = time.time()
    inject(kind, target, session=session)

    def repaired() -> list[Any] | None:
        fresh = sup.read()[before:]
        ends = [e for e in fresh if isinstance(e, Repair)]
        return fresh if ends and any(isinstance(e, Recovered) and e.at >= ends[0].at for e in fresh) else None

    fresh = wait_for(repaired, 120) or sup.read()[before:]
    healthy = wait_for(lambda: health(session), 60) is not None
    done = time.time()
    diagnoses = [[list(d) for d in e.diagnoses] for e in fresh if isinstance(e, Diagnosis)]
    started = [set(e.start_order) for e in fresh if isinstance(e, RepairStarted)]
    detected = min((e.at for e in fresh if e.KIND is EventKind.DETECTION), default=None)
    diagnosed = min((e.at for e in fresh if isinstance(e, Diagnosis)), default=None)
    return {
        "diagnoses": diagnoses,
        "restart_sets": started,
        "healthy": healthy,
        "fault_to_healthy": done - injected,
        "fault_to_diagnosis": None if diagnosed is None else diagnosed - injected,
        "detection_to_diagnosis": None if detected is None or diagnosed is None else diagnosed - detected,
    }


def idle_cost(pid: int, seconds: float) -> tuple[float, float]:
    process = psutil.Process(pid)
    before = process.cpu_times()
    started = time.monotonic()
    time.sleep(seconds)
    after = process.cpu_times()
    wall = time.monotonic() - started
    cpu = 100.0 * (after.user + after.system - before.user - before.system) / wall
    return cpu, process.memory_info().rss / 2**20


@pytest.mark.timeout(3600)
def test_bench_supervise_seed_experiments_auto_and_seed_window(tmp_path: Path, benchmark: Any) -> None:
    model = unbudgeted_model(tmp_path)
    deadline = time.monotonic() + BUDGET
    results: dict[str, dict[str, list[dict[str, Any]]]] = {w: {} for w in WINDOWS}
    cost: dict[str, tuple[float, float]] = {}
    stack = start_stack(model, log_dir=tmp_path)  # started again if a service exits while starting
    session = open_client(stack.endpoint, role="operator")
    try:

        def measure() -> None:
            for window in WINDOWS:
                sup = Supervisor(model, stack, tmp_path, window)
                try:
                    if wait_for(lambda: health(session), 120) is None:
                        continue
                    if window == "auto":
                        cost["idle"] = idle_cost(sup.process.pid, IDLE)
                    for _ in range(RUNS):
                        for kind, target, *_rest in EXPERIMENTS:
                            if time.monotonic() >= deadline:
                                return
                            try:
                                outcome = one_fault(sup, session, kind, target)
                            except Exception as error:  # a loaded machine: an injection that timed out
                                outcome = {
                                    "diagnoses": [],
                                    "restart_sets": [],
                                    "healthy": False,
                                    "fault_to_healthy": float("nan"),
                                    "fault_to_diagnosis": None,
                                    "detection_to_diagnosis": None,
                                    "error": str(error),
                                }
                            results[window].setdefault(f"{kind} {target}", []).append(outcome)
                            wait_for(lambda: health(session), 30)
                finally:
                    sup.stop()

        benchmark.pedantic(measure, rounds=1, iterations=1)
    finally:
        session.close()
        stack.stop()
    assert ZenohProcessControl  # the control the supervisor drives the launcher with

    lines = [
        f"seed Section 6.5 through `mbd supervise` ({RUNS} run(s) each; seconds, median)",
        f"{'experiment':16s} {'window':6s} {'fault->healthy':>15s} {'fault->diagnosis':>17s} "
        f"{'wrong':>6s} {'seed':>6s}",
    ]
    wrong_total = 0
    for kind, target, expected, restart, seed in EXPERIMENTS:
        name = f"{kind} {target}"
        for window in WINDOWS:
            runs = results[window].get(name, [])
            if not runs:
                continue
            wrong = sum(
                1
                for r in runs
                if r["diagnoses"][:1] != [expected] or r["restart_sets"][:1] != [restart] or not r["healthy"]
            )
            wrong_total += wrong if window == "auto" else 0
            to_diag = [r["fault_to_diagnosis"] for r in runs if r["fault_to_diagnosis"] is not None]
            lines.append(
                f"{name:16s} {window:6s} {statistics.median(r['fault_to_healthy'] for r in runs):15.2f} "
                f"{statistics.median(to_diag) if to_diag else float('nan'):17.2f} {wrong:6d} "
                f"{seed if seed is not None else float('nan'):6.0f}"
            )
    if "idle" in cost:
        lines.append(
            f"supervisor on the idle stack over {IDLE:g} s: {cost['idle'][0]:.2f} % of one core, "
            f"{cost['idle'][1]:.1f} MB RSS"
        )
    benchmark.extra_info["table"] = lines
    benchmark.extra_info["results"] = {
        w: {
            k: [{**r, "restart_sets": [sorted(s) for s in r["restart_sets"]]} for r in v] for k, v in results[w].items()
        }
        for w in WINDOWS
    }
    print("\n" + "\n".join(lines))
    assert any(results[w] for w in WINDOWS), "no experiment could be run"
