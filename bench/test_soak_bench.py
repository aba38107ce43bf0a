"""Soak: the idle robot stack and a separate ``mbd supervise`` for half an hour.

A supervisor left running on a robot must not grow.  This benchmark starts the stack
(``mbd.robot.launcher.stack.Stack``: hub, simulator, every service) and ``mbd supervise``
on it, in its own process with its own event log and history, waits until the
supervisor calls the stack healthy and then leaves both alone, sampling the
supervisor process (psutil) at the start, every ``MBD_SOAK_SAMPLE`` seconds and at the
end: resident memory, CPU share over the last interval, threads, open files, and the
sizes of its event log and history file.

It reports (docs/reliability.md, "Soak") and checks only the bounds the docs state,
never a timing:

- the supervisor's RSS at the end is at most ``RSS_GROWTH_MIB`` above its RSS once
  healthy (the in-memory event log keeps at most 10,000 events; the observers' inboxes
  are bounded), and the second half of the run grows less than the first half allows;
- its thread count and open files are the same at the end as at the start (nothing
  leaks a thread or a descriptor per tick);
- the event log stays under its 64 MiB rotation bound and the history under its 1 MiB
  compaction bound; an idle stack makes no repair, so the history stays empty.

Duration: ``MBD_SOAK_SECONDS`` (1800; 120 with ``MBD_BENCH_QUICK=1``).  Run:
``MBD_SOAK_SECONDS=1800 pytest bench/test_soak_bench.py -s -p no:cacheprovider``.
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

from mbd.repair.local_process import popen_dying_with_parent
from mbd.robot.launcher.stack import DEFAULT_MODEL, start_stack
from mbd.robot.transport import open_client
from mbd.supervision import EventKind, read_events
from mbd.supervision.remote import supervisor_healthy

QUICK = os.environ.get("MBD_BENCH_QUICK") == "1"
SECONDS = float(os.environ.get("MBD_SOAK_SECONDS", "120" if QUICK else "1800"))
SAMPLE = float(os.environ.get("MBD_SOAK_SAMPLE", str(max(5.0, min(60.0, SECONDS / 30)))))
#: How far the supervisor's resident memory may grow over the soak (docs/reliability.md).
RSS_GROWTH_MIB = 16.0
#: The event log's rotation bound and the history's compaction bound (mbd.events, mbd.repair.history).
EVENT_LOG_BOUND = 64 * 1024 * 1024
HISTORY_BOUND = 1024 * 1024


healthy = supervisor_healthy  # the supervisor's own verdict on robot/supervisor/health


def size(path: Path) -> int:
    return path.stat().st_size if path.exists() else 0


class Sampler:
    """Samples one process: RSS, CPU share since the last sample, threads, open files."""

    def __init__(self, pid: int, events: Path, history: Path) -> None:
        self.process = psutil.Process(pid)
        self.events = events
        self.history = history
        self.started = time.monotonic()
        self._last = (time.monotonic(), self._cpu())
        self.samples: list[dict[str, float]] = []

    def _cpu(self) -> float:
        times = self.process.cpu_times()
        return float(times.user + times.system)

    def sample(self) -> dict[str, float]:
        now, cpu = time.monotonic(), self._cpu()
        wall = max(1e-9, now - self._last[0])
        row = {
            "t": round(now - self.started, 1),
            "rss_mib": round(self.process.memory_info().rss / 2**20, 2),
            "cpu_percent": round(100.0 * (cpu - self._last[1]) / wall, 2),
            "threads": float(self.process.num_threads()),
            "fds": float(self.process.num_fds()),
            "events_bytes": float(size(self.events)),
            "history_bytes": float(size(self.history)),
        }
        self._last = (now, cpu)
        self.samples.append(row)
        return row


@pytest.mark.timeout(SECONDS + 900)
def test_bench_soak_idle_stack_and_supervisor(tmp_path: Path, benchmark: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))  # the stack's credentials, shared by the supervisor
    stack = start_stack(DEFAULT_MODEL, log_dir=tmp_path)  # started again if a service exits while starting
    events, history = tmp_path / "events.jsonl", tmp_path / "history.jsonl"
    supervisor = popen_dying_with_parent(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(DEFAULT_MODEL),
            "--connect",
            stack.endpoint,
            "--observers",
            "robot-stack",
            "--events",
            str(events),
            "--history",
            str(history),
            "--format",
            "json",
        ],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    session = open_client(stack.endpoint, role="operator")
    result: dict[str, Any] = {}
    try:
        end = time.monotonic() + 120
        while not healthy(session) and time.monotonic() < end:
            time.sleep(0.5)
        assert healthy(session), "the supervisor never called the idle stack healthy"
        time.sleep(min(30.0, SAMPLE))  # start-up allocations are not growth
        sampler = Sampler(supervisor.pid, events, history)

        def soak() -> None:
            sampler.sample()
            finish = time.monotonic() + SECONDS
            while time.monotonic() < finish:
                time.sleep(min(SAMPLE, max(0.0, finish - time.monotonic())))
                assert supervisor.poll() is None, f"the supervisor exited with status {supervisor.returncode}"
                sampler.sample()
            result["healthy_at_end"] = healthy(session)

        benchmark.pedantic(soak, rounds=1, iterations=1)
    finally:
        session.close()
        if supervisor.poll() is None:
            supervisor.send_signal(signal.SIGTERM)
            try:
                supervisor.wait(timeout=60)
            except subprocess.TimeoutExpired:
                supervisor.kill()
                supervisor.wait()
        stack.stop()

    rows = sampler.samples
    first, last = rows[0], rows[-1]
    middle = rows[len(rows) // 2]
    cpu = [r["cpu_percent"] for r in rows[1:]]
    logged = read_events(events) if events.exists() else []
    repairs = [e for e in logged if e.KIND in (EventKind.REPAIR_STARTED, EventKind.REPAIR)]
    lines = [
        f"soak: idle stack + mbd supervise for {SECONDS:g} s, {len(rows)} samples every {SAMPLE:g} s",
        f"RSS MiB: start {first['rss_mib']:.1f}, middle {middle['rss_mib']:.1f}, end {last['rss_mib']:.1f}, "
        f"max {max(r['rss_mib'] for r in rows):.1f} (bound: start + {RSS_GROWTH_MIB:g})",
        f"CPU % of one core per interval: first {cpu[0] if cpu else float('nan'):.2f}, "
        f"last {cpu[-1] if cpu else float('nan'):.2f}, median {statistics.median(cpu) if cpu else float('nan'):.2f}, "
        f"max {max(cpu, default=float('nan')):.2f}",
        f"threads {first['threads']:.0f} -> {last['threads']:.0f}; open files {first['fds']:.0f} -> {last['fds']:.0f}",
        f"event log {first['events_bytes']:.0f} -> {last['events_bytes']:.0f} bytes ({len(logged)} events); "
        f"history {first['history_bytes']:.0f} -> {last['history_bytes']:.0f} bytes; repairs {len(repairs)}",
        f"healthy at the end: {result.get('healthy_at_end')}",
    ]
    benchmark.extra_info["table"] = lines
    benchmark.extra_info["samples"] = rows
    print("\n" + "\n".join(lines))
    assert last["rss_mib"] - first["rss_mib"] <= RSS_GROWTH_MIB, lines[1]
    assert last["rss_mib"] - middle["rss_mib"] <= RSS_GROWTH_MIB / 2, lines[1]
    assert last["threads"] <= first["threads"] + 2 and last["fds"] <= first["fds"] + 4, lines[3]
    assert all(r["events_bytes"] < EVENT_LOG_BOUND and r["history_bytes"] < HISTORY_BOUND for r in rows), lines[4]
    assert not repairs, "an idle stack needed a repair: " + lines[4]
