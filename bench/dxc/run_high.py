"""High-cardinality groups: how long mbd takes to the complete compact group, and deadlines.

Usage (from the repository root, on one core)::

    taskset -c 0 python bench/dxc/run_high.py                    # bench/dxc/high, 10 s each
    taskset -c 0 python bench/dxc/run_high.py --c6288 5          # plus five c6288 triple faults
    taskset -c 0 python bench/dxc/run_high.py --deadline 0.2     # every call cut at 0.2 s

For each scenario of ``bench/dxc/high`` (8-17 injected faults, see
``bench/dxc/generate.py --high``) the circuit is compiled once and
``Diagnoser.diagnose(obs, timeout=T)`` is timed with ``time.perf_counter``
around the call.  A row says whether the group was complete within T, its
exact size and number of products, whether the size equals the checked
ground truth (``.group.json``, checked by ``bench/dxc/check_groups.py``), and
how far the call went past T.  ``--c6288 N`` adds N c6288 scenarios with three
inverted gates and minimum cardinality 3 (seed fixed), the hardest three-fault
groups of the ISCAS set.  Writes ``bench/dxc/high_results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import mbd  # noqa: E402
from mbd.circuits.netlist import circuit_of  # noqa: E402
from mbd.models.dxc import read_scenario_file, read_system  # noqa: E402

__all__ = ["main"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"
HIGH = ROOT / "bench" / "dxc" / "high"


def _c6288_triples(count: int, seed: int) -> list[tuple[str, dict[str, bool]]]:
    path = str(SYSTEMS / "c6288.xml.xz")
    model = read_system(path)
    diagnoser = mbd.Diagnoser(mbd.load_model(path))
    theory = diagnoser.theory
    circuit = circuit_of(theory)
    assert circuit is not None
    rng = random.Random(seed)
    driven = [theory.index[o] for o in model.outputs if theory.index[o] in circuit.driver]
    out: list[tuple[str, dict[str, bool]]] = []
    while len(out) < count:
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        faults = rng.sample(range(len(theory.components)), 3)
        values = circuit.simulate(inputs, flips={c: 1 for c in faults})
        nominal = circuit.simulate(inputs)
        if all(values[a] == nominal[a] for a in driven):
            continue
        obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
        obs.update({o: bool(values.get(theory.index[o], 0)) for o in model.outputs})
        if diagnoser.diagnose(obs, max_card=2).size:  # keep minimum cardinality 3
            continue
        out.append((f"c6288.triple{len(out)}", obs))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deadline", type=float, default=10.0, help="seconds per call (default 10)")
    parser.add_argument("--c6288", type=int, default=0, help="also this many c6288 triple faults")
    parser.add_argument("--circuits", nargs="*", default=None)
    parser.add_argument("--out", default=str(ROOT / "bench" / "dxc" / "high_results.json"))
    args = parser.parse_args(argv)
    work: list[tuple[str, str, dict[str, bool], dict[str, object] | None]] = []
    for scn in sorted(HIGH.glob("*/*.scn")):
        circuit = scn.name.split(".")[0]
        if args.circuits and circuit not in args.circuits:
            continue
        truth = json.loads(scn.with_suffix(".group.json").read_text(encoding="utf-8"))
        work.append((circuit, scn.name, read_scenario_file(str(scn)).observations, truth))
    if args.c6288:
        work += [("c6288", name, obs, None) for name, obs in _c6288_triples(args.c6288, seed=5)]
    diagnosers: dict[str, mbd.Diagnoser] = {}
    rows = []
    for circuit, name, obs, truth in work:
        if circuit not in diagnosers:
            diagnosers[circuit] = mbd.Diagnoser(mbd.load_model(str(SYSTEMS / f"{circuit}.xml.xz")))
        started, cpu = time.perf_counter(), time.process_time()
        result = diagnosers[circuit].diagnose(obs, timeout=args.deadline)
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu
        row = {
            "scenario": name,
            "seconds": round(wall, 4),
            "cpu_seconds": round(cpu, 4),
            "over_ms": round(1000 * (wall - args.deadline), 1),
            "complete": result.complete,
            "size": result.size,
            "products": len(result.groups),
            "cardinality": result.stats.get("cardinality"),
            "truth_size": None if truth is None else truth["size"],
            "truth_complete": None if truth is None else truth["complete"],
        }
        rows.append(row)
        print(
            f"{name:18} {wall:8.3f} s (cpu {cpu:6.3f} s, load {os.getloadavg()[0]:4.1f}) complete={result.complete!s:5} size={result.size:>10} "
            f"products={len(result.groups):>6} k={row['cardinality']} truth={row['truth_size']}",
            flush=True,
        )
    done = [r for r in rows if r["complete"]]
    times = sorted(float(r["seconds"]) for r in rows)
    summary = {
        "deadline": args.deadline,
        "scenarios": len(rows),
        "complete": len(done),
        "median_seconds": statistics.median(times) if times else None,
        "max_over_ms": max((float(r["over_ms"]) for r in rows if not r["complete"]), default=None),
        "size_mismatch": [
            r["scenario"] for r in rows if r["complete"] and r["truth_complete"] and r["size"] != r["truth_size"]
        ],
    }
    print(json.dumps(summary))
    out = Path(args.out)
    handle, temp = tempfile.mkstemp(dir=out.parent, prefix=out.name, suffix=".tmp")
    with os.fdopen(handle, "w", encoding="utf-8") as stream:
        json.dump({"summary": summary, "rows": rows}, stream, indent=1)
    os.replace(temp, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
