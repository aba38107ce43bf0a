"""The web stack example (nginx, a backend, redis-server) under ``mbd supervise --launch``:
fault to healthy for its three faults, median of ``MBD_BENCH_RUNS`` (5).

Numbers, not timed tests.  One supervised stack; each fault (SIGSTOP of the backend, SIGKILL
of redis-server, SIGKILL of nginx's master and worker) is injected, and the time is taken
until the supervisor reported ``recovered`` and the bench's own probes find every program
answering (the site through nginx, nginx's status page, the backend, a Redis PING).
The example's restart budget (10 within 600 s) is lifted for the run.  Baseline in the same run: the stack's cold start, from ``mbd supervise --launch`` to the
same probes answering.  The load average is printed beside every figure.
Run: ``pytest bench/test_web_stack_bench.py -s``.
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mbd.supervision import Diagnosis, EventKind, Repair  # noqa: E402
from tests.supervision.web_stack_helpers import SupervisedStack, programs, require_programs, wait_for  # noqa: E402

RUNS = int(os.environ.get("MBD_BENCH_RUNS", "5"))
FAULTS = ("stop backend", "kill redis", "kill nginx")


def ports(folder: Path) -> tuple[int, int, int]:
    model = (folder / "web_stack.xml").read_text()
    nginx = int((folder / "nginx.conf").read_text().split("listen 127.0.0.1:")[1].split(";")[0])
    backend = int(model.split("--port ")[1].split()[0])
    redis = int(model.split("--redis-port ")[1].split('"')[0])
    return nginx, backend, redis


def answering(folder: Path) -> bool:
    nginx, backend, redis = ports(folder)
    try:
        for url in (
            f"http://127.0.0.1:{nginx}/health",
            f"http://127.0.0.1:{nginx}/nginx-health",
            f"http://127.0.0.1:{backend}/health",
        ):
            with urllib.request.urlopen(url, timeout=1) as answer:
                if answer.status != 200:
                    return False
        with socket.create_connection(("127.0.0.1", redis), timeout=1) as link:
            link.sendall(b"PING\r\n")
            return link.recv(64).startswith(b"+PONG")
    except OSError:
        return False


def inject(fault: str, pids: dict[str, int]) -> None:
    if fault == "stop backend":
        os.kill(pids["backend"], signal.SIGSTOP)
    elif fault == "kill redis":
        os.kill(pids["redis"], signal.SIGKILL)
    else:
        os.killpg(os.getpgid(pids["nginx"]), signal.SIGKILL)


def one_fault(stack: SupervisedStack, fault: str) -> dict[str, Any]:
    pids = wait_for(lambda: (lambda p: p if len(p) == 3 else None)(programs(stack.process.pid)), 60)
    before = len(stack.read())
    began = time.time()
    inject(fault, pids)

    def recovered() -> list[Any] | None:
        fresh = stack.read()[before:]
        ends = [e for e in fresh if isinstance(e, Repair)]
        return fresh if ends and any(e.KIND is EventKind.RECOVERED and e.at >= ends[0].at for e in fresh) else None

    fresh = wait_for(recovered, 120, f"recovery after {fault}")
    wait_for(lambda: answering(stack.folder), 60, "the programs answering")
    done = time.time()
    diagnoses = [[sorted(d) for d in e.diagnoses] for e in fresh if isinstance(e, Diagnosis)]
    detected = min(e.at for e in fresh if e.KIND is EventKind.DETECTION)
    return {
        "fault_to_healthy": done - began,
        "fault_to_detection": detected - began,
        "diagnoses": diagnoses,
        "load": os.getloadavg()[0],
    }


@pytest.mark.timeout(1800)
def test_bench_web_stack_fault_to_healthy(tmp_path: Path, benchmark: Any) -> None:
    require_programs()
    results: dict[str, list[dict[str, Any]]] = {f: [] for f in FAULTS}
    cold: list[tuple[float, float]] = []

    def measure() -> None:
        began = time.monotonic()
        stack = SupervisedStack(tmp_path, budget=1000)  # 15 faults: the example's budget would escalate
        try:
            wait_for(lambda: answering(tmp_path), 120, "the stack's cold start")
            cold.append((time.monotonic() - began, os.getloadavg()[0]))
            wait_for(lambda: stack.count(EventKind.STARTED), 60)
            for _ in range(RUNS):
                for fault in FAULTS:
                    results[fault].append(one_fault(stack, fault))
                    time.sleep(1.0)  # the supervisor's picture settles before the next fault
        finally:
            stack.stop()

    benchmark.pedantic(measure, rounds=1, iterations=1)
    print()
    print(f"baseline: cold start to every program answering {cold[0][0]:.2f} s (load average {cold[0][1]:.2f})")
    expected = {"stop backend": [["backend"]], "kill redis": [["redis"]], "kill nginx": [["nginx"]]}
    for fault in FAULTS:
        runs = results[fault]
        times = [r["fault_to_healthy"] for r in runs]
        detection = [r["fault_to_detection"] for r in runs]
        loads = [r["load"] for r in runs]
        right = sum(1 for r in runs if r["diagnoses"] and r["diagnoses"][0] == expected[fault])
        print(
            f"{fault:13s} fault to healthy median {statistics.median(times):.2f} s"
            f" (min {min(times):.2f}, max {max(times):.2f}, n={len(times)}),"
            f" fault to detection median {statistics.median(detection):.2f} s,"
            f" diagnosis {expected[fault][0]} in {right}/{len(runs)}, load average {statistics.median(loads):.2f}"
        )
        assert right == len(runs), runs
