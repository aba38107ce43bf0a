"""Three ``mbd demo`` runs at once on one host: each stack's supervisor sees its own stack only,
and all three end healthy (bounded: three runs of one fault each, 600 s at most each)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mbd.observers.session import free_endpoint
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.mark.timeout(1500)
def test_three_demos_at_once_on_one_host_all_end_healthy(tmp_path: Path) -> None:
    runs = []
    for index in range(3):
        report = tmp_path / f"report{index}.json"
        events = tmp_path / f"events{index}.jsonl"
        out = open(tmp_path / f"demo{index}.txt", "wb")
        argv = [
            sys.executable,
            "-m",
            "mbd",
            "demo",
            "--fault",
            "kill:WM",
            "--endpoint",
            free_endpoint(),
            "--report",
            str(report),
            "--events",
            str(events),
            "--duration",
            "600",
        ]
        runs.append(
            (
                popen_dying_with_parent(
                    argv, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
                ),
                report,
                events,
                tmp_path / f"demo{index}.txt",
            )
        )
        time.sleep(2.0)  # three stacks need not start in the same instant
    started = time.monotonic()
    try:
        for process, *_ in runs:
            process.wait(timeout=max(1.0, 1300 - (time.monotonic() - started)))
    finally:
        for process, *_ in runs:
            if process.poll() is None:
                stop_process_group(process, 10)
    print(f"three demos took {time.monotonic() - started:.0f} s, load average {os.getloadavg()}")
    for process, report, events, output in runs:
        assert process.returncode == 0, output.read_text(errors="replace")[-3000:]
        data = json.loads(report.read_text())
        assert data["healthy"] is True
        assert data["diagnoses"] and all(d["diagnoses"] == [["WM"]] for d in data["diagnoses"]), data["diagnoses"]
        assert [r["started"] for r in data["repairs"]] == [["WM"]]
        kinds = [json.loads(line)["kind"] for line in events.read_text().splitlines() if line.strip()]
        assert "escalation" not in kinds and "repair-refused" not in kinds
