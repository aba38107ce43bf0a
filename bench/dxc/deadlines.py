"""Deadline overshoot: how far a public ``diagnose(..., timeout=t)`` call goes past ``t``.

Usage (from the repository root, on one core)::

    taskset -c 1 python bench/dxc/deadlines.py                       # every scenario, 0.05 0.2 1 s
    taskset -c 1 python bench/dxc/deadlines.py --deadlines 0.2 --circuits c7552 c6288
    taskset -c 1 python bench/dxc/deadlines.py --worst 5             # the five worst calls too

Every scenario under ``benchmarks/dxc/scenarios`` (the vendored shared ones),
``bench/dxc/scenarios`` (generated, every ISCAS circuit) and ``bench/dxc/high``
(8-17 injected faults) is diagnosed once per deadline through the public API,
``mbd.Diagnoser(mbd.load_model(catalog))`` built once per circuit (not timed),
then ``diagnose(sample, timeout=t)`` timed with ``time.perf_counter`` around the
call, the compact presentation (``size``, ``groups``) included.  The overshoot
of a call is its wall time minus ``t``; a call that finishes before ``t`` has a
negative overshoot.  The table gives, per circuit, the number of calls, how
many were cut by the deadline, and the worst overshoot in milliseconds; the
target is at most 50 ms everywhere.  Beside it, the worst CPU time past the
deadline: the process's CPU time from the moment a timer thread sees the
deadline pass to the end of the call (0 for a call that ends before).  A call
whose wall time is far past the deadline while its CPU time past it is small
was held back by the scheduler (a loaded machine), not by a step that ignores
the deadline.  Writes ``bench/dxc/deadlines.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import mbd  # noqa: E402
from mbd.models.dxc import read_scenario_file  # noqa: E402
from mbd.repair.history import atomic_write_text  # noqa: E402

__all__ = ["scenario_files", "measure", "main"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"
FOLDERS = (
    ROOT / "benchmarks" / "dxc" / "scenarios",
    ROOT / "bench" / "dxc" / "scenarios",
    ROOT / "bench" / "dxc" / "high",
)
#: The target: no call goes further past its deadline than this.
TARGET_MS = 50.0


def scenario_files(circuits: list[str] | None = None) -> dict[str, list[Path]]:
    """Circuit -> every scenario file of bench/ and benchmarks/ for it, in name order."""
    out: dict[str, list[Path]] = {}
    for folder in FOLDERS:
        for path in sorted(folder.glob("*/*.scn*")):
            circuit = path.parent.name
            if circuits and circuit not in circuits:
                continue
            out.setdefault(circuit, []).append(path)
    return out


def measure(diagnoser: mbd.Diagnoser, observations: dict[str, bool], timeout: float) -> dict[str, object]:
    """One timed public call: wall seconds, overshoot, completeness, size."""
    at_deadline: list[float] = []
    watch = threading.Timer(timeout, lambda: at_deadline.append(time.process_time()))
    watch.daemon = True
    started = time.perf_counter()
    watch.start()
    result = diagnoser.diagnose(observations, timeout=timeout)
    size = result.size
    products = len(result.groups)
    wall = time.perf_counter() - started
    cpu_end = time.process_time()
    watch.cancel()
    watch.join()
    past = cpu_end - at_deadline[0] if at_deadline else 0.0
    return {
        "seconds": wall,
        "over_ms": 1000 * (wall - timeout),
        "cpu_over_ms": 1000 * past,
        "complete": result.complete,
        "size": size,
        "products": products,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deadlines", type=float, nargs="*", default=[0.05, 0.2, 1.0])
    parser.add_argument("--circuits", nargs="*", default=None)
    parser.add_argument("--worst", type=int, default=3, help="list this many worst calls")
    parser.add_argument("--out", default=str(ROOT / "bench" / "dxc" / "deadlines.json"))
    args = parser.parse_args(argv)
    start_load = os.getloadavg()
    print("load average at start: " + " ".join(f"{x:.2f}" for x in start_load), flush=True)
    rows: list[dict[str, object]] = []
    table = []
    for circuit, files in scenario_files(args.circuits).items():
        diagnoser = mbd.Diagnoser(mbd.load_model(str(SYSTEMS / f"{circuit}.xml.xz")))
        samples = [(str(p.relative_to(ROOT)), read_scenario_file(str(p)).observations) for p in files]
        worst = worst_cpu = -1e9
        cut = 0
        for timeout in args.deadlines:
            for name, obs in samples:
                row = {"circuit": circuit, "scenario": name, "timeout": timeout, **measure(diagnoser, obs, timeout)}
                rows.append(row)
                worst = max(worst, float(row["over_ms"]))  # type: ignore[arg-type]
                worst_cpu = max(worst_cpu, float(row["cpu_over_ms"]))  # type: ignore[arg-type]
                cut += 0 if row["complete"] else 1
        entry = {
            "circuit": circuit,
            "scenarios": len(samples),
            "calls": len(samples) * len(args.deadlines),
            "cut": cut,
            "worst_over_ms": round(worst, 1),
            "worst_cpu_over_ms": round(worst_cpu, 1),
        }
        table.append(entry)
        print(
            f"{circuit:6} {entry['calls']:5} calls, {cut:4} cut by the deadline, "
            f"worst overshoot {worst:8.1f} ms (CPU past it {worst_cpu:6.1f} ms)",
            flush=True,
        )
    rows.sort(key=lambda r: -float(r["over_ms"]))  # type: ignore[arg-type]
    print(
        "\n| circuit | scenarios | calls | cut by the deadline | worst overshoot ms | worst CPU ms past the deadline |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for entry in table:
        print(
            f"| {entry['circuit']} | {entry['scenarios']} | {entry['calls']} | {entry['cut']} "
            f"| {entry['worst_over_ms']} | {entry['worst_cpu_over_ms']} |"
        )
    for row in rows[: args.worst]:
        print(
            f"worst: {row['scenario']} at {row['timeout']} s: {float(row['seconds']):.3f} s "  # type: ignore[arg-type]
            f"({float(row['over_ms']):+.1f} ms, CPU past it {float(row['cpu_over_ms']):.1f} ms), complete={row['complete']}"
        )  # type: ignore[arg-type]
    load = os.getloadavg()
    print(f"load average at end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    over = [e for e in table if float(e["worst_over_ms"]) > TARGET_MS]  # type: ignore[arg-type]
    print(f"{len(over)} circuit(s) over the {TARGET_MS:.0f} ms target")
    atomic_write_text(
        Path(args.out),
        json.dumps(
            {
                "deadlines": args.deadlines,
                "load_start": start_load,
                "load_end": load,
                "circuits": table,
                "worst": rows[:20],
            },
            indent=1,
        ),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
