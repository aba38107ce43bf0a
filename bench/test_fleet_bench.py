"""Robots per base station: the fleet view's CPU and event latency as robots are added.

``pytest bench/test_fleet_bench.py --benchmark-only -s`` measures two things:

- the fleet view's cost per status sample (:class:`mbd.fleet.state.FleetState`,
  pytest-benchmark), against the baseline of reading the same JSON sample: each
  robot's supervisor sends one a second, plus one per event;
- a live fleet on this machine: a base station's router (``mbd router``) and the
  fleet view (``mbd fleet --format json``), then robots added one group at a time
  (the three-service robot of ``sam_models/fleet_robot.xml``, each with its
  router linked to the base station over TLS on loopback and its own
  ``mbd supervise --namespace``), up to :data:`MAX_ROBOTS`
  (``$MBD_FLEET_BENCH_ROBOTS``) or until a stack cannot start.  At each size: the
  fleet view's CPU (percent of one core) over :data:`IDLE` seconds, and the latency
  from a supervisor's detection event (its ``at``) to the fleet view's line for
  that robot going unhealthy (a WM deadlock injected into the newest robot).

The load average is printed beside every figure; docs/fleet.md extrapolates to 100 robots.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mbd.fleet.state import FleetState  # noqa: E402
from mbd.security.pki import init_security  # noqa: E402
from tests.fleet.deploy import MODEL, Process, fleet_records, last_health, mbd, state_env  # noqa: E402

MAX_ROBOTS = int(os.environ.get("MBD_FLEET_BENCH_ROBOTS", "4"))
STEPS = [n for n in (1, 2, 4, 6, 8, 12, 16) if n <= MAX_ROBOTS] or [1]
IDLE = 10.0
SAMPLE = json.dumps(
    {
        "at": 1.0,
        "healthy": True,
        "phase": "monitoring",
        "reason": "",
        "live_view": "",
        "health": {
            "healthy": True,
            "phase": "monitoring",
            "unknown": [],
            "false": [],
            "inconsistent": False,
            "components": [],
        },
    }
)


def load() -> str:
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


@pytest.mark.benchmark(group="fleet status sample")
def test_one_status_sample_in_the_fleet_state(benchmark: Any, record_result: Any) -> None:
    state = FleetState()
    names = [f"r{k}" for k in range(100)]
    for name in names:
        state.alive(name, True, 0.0)
    clock = iter(range(10**9))

    def apply() -> None:
        now = next(clock) * 1e-3
        state.status(names[int(now * 1000) % 100], SAMPLE, now)

    benchmark(apply)
    record_result("fleet status sample", "ours", benchmark)
    print(f"\none status sample applied to a fleet of 100: {benchmark.stats.stats.median * 1e6:.1f} us ({load()})")


@pytest.mark.benchmark(group="fleet status sample")
def test_baseline_reading_the_json_sample(benchmark: Any, record_result: Any) -> None:
    benchmark(json.loads, SAMPLE)
    record_result("fleet status sample", "baseline", benchmark)


def _cpu(process: psutil.Process, seconds: float) -> float:
    start = sum(process.cpu_times()[:2]) + sum(sum(c.cpu_times()[:2]) for c in process.children(recursive=True))
    began = time.monotonic()
    time.sleep(seconds)
    used = sum(process.cpu_times()[:2]) + sum(sum(c.cpu_times()[:2]) for c in process.children(recursive=True))
    return 100.0 * (used - start) / (time.monotonic() - began)


@pytest.mark.live
@pytest.mark.timeout(2400)
def test_robots_per_base_station(benchmark: Any, tmp_path: Path) -> None:
    security = init_security(tmp_path / "pki", robots=[f"r{k + 1}" for k in range(max(STEPS))])
    env = state_env(tmp_path / "state", security)
    base_endpoint = "tls/127.0.0.1:17930"
    started: list[Process] = []
    rows: list[dict[str, Any]] = []

    def run(name: str, *argv: str) -> Process:
        process = Process(mbd(*argv), env, tmp_path / f"{name}.log")
        started.append(process)
        return process

    try:
        base = run("base", "router", "--listen", base_endpoint)
        base.wait_line("router on", 60)
        fleet = run("fleet", "fleet", "--connect", base_endpoint, "--format", "json")
        time.sleep(3.0)
        robots: list[str] = []
        for size in STEPS:
            while len(robots) < size:
                name = f"r{len(robots) + 1}"
                port = 17931 + len(robots)
                local = f"tls/127.0.0.1:{port}"
                stack = run(
                    f"robot-{name}",
                    "robot",
                    "--model",
                    str(MODEL),
                    "--namespace",
                    name,
                    "--listen",
                    local,
                    "--link",
                    base_endpoint,
                    "--start-timeout",
                    "150",
                )
                try:
                    stack.wait_line("robot stack", 200)
                except AssertionError:
                    print(f"\n{name} did not start ({load()}): the machine holds {len(robots)} robots")
                    break
                run(
                    f"supervise-{name}",
                    "supervise",
                    str(MODEL),
                    "--namespace",
                    name,
                    "--connect",
                    local,
                    "--format",
                    "json",
                    "--history",
                    str(tmp_path / f"{name}-history.json"),
                )
                robots.append(name)
            if len(robots) < size:
                break
            for name in robots:
                fleet.wait_for(lambda _: last_health(fleet, name) == "healthy", 180, f"{name} healthy")
            time.sleep(3.0)
            cpu = _cpu(psutil.Process(fleet.process.pid), IDLE)
            newest = robots[-1]
            supervisor = next(p for p in started if p.log.name == f"supervise-{newest}.log")
            fault_at = time.time()
            done = Process(
                mbd(
                    "inject",
                    "deadlock",
                    "WM",
                    "--endpoint",
                    f"tls/127.0.0.1:{17930 + len(robots)}",
                    "--namespace",
                    newest,
                ),
                env,
                tmp_path / f"inject-{newest}.log",
            )
            done.process.wait(60)
            detection = supervisor.wait_for(
                lambda e: next((r for r in e if r.get("kind") == "detection" and r["at"] >= fault_at), None),
                120,
                f"detection on {newest}",
            )
            line = fleet.wait_for(
                lambda _: next(
                    (r for r in fleet_records(fleet, newest) if r["health"] == "unhealthy" and r["at"] >= fault_at),
                    None,
                ),
                60,
                "unhealthy",
            )
            fleet.wait_for(lambda _: last_health(fleet, newest) == "healthy", 180, f"{newest} healthy again")
            row = {
                "robots": len(robots),
                "fleet_cpu_percent": round(cpu, 2),
                "latency_s": round(line["seen_at"] - detection["at"], 3),
                "rss_mb": round(psutil.Process(fleet.process.pid).memory_info().rss / 2**20, 1),
                "load": load(),
            }
            rows.append(row)
            print(f"\n{row}", flush=True)
    finally:
        for process in reversed(started):
            process.stop()
    benchmark.extra_info["rows"] = rows
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)
    print("\nrobots  fleet view CPU %  detection-to-fleet-line s  RSS MiB  load")
    for row in rows:
        print(
            f"{row['robots']:6d}  {row['fleet_cpu_percent']:16.2f}  {row['latency_s']:25.3f}  {row['rss_mb']:7.1f}"
            f"  {row['load']}"
        )
    assert rows, "not even one robot started"
