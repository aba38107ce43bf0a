"""Probe: k injected faults whose minimum cardinality is at least k, ours against plain RC2.

Usage (from the repository root)::

    python bench/dxc/multi_fault_probe.py c3540 --faults 3 --count 4 --seed 5

Injects k inverted gates under random inputs (seed fixed), keeps draws whose
minimum cardinality is at least 3, and prints the group size, our time,
whether we finished, and the same for the plain RC2 baseline (60 s limit) and
whether the two groups agree.  Not part of the table: the generated scenarios
carry exhaustive ground truth, which is out of reach for three faults in the
large circuits.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mbd.circuits.netlist import circuit_of, compile_circuit  # noqa: E402
from mbd.models.dxc import read_system  # noqa: E402
from mbd.search.maxsat import MaxSatEngine, PlainRc2Engine  # noqa: E402

__all__ = ["main"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("circuit")
    parser.add_argument("--faults", type=int, default=3)
    parser.add_argument("--count", type=int, default=4)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--baseline-seconds", type=float, default=60.0)
    args = parser.parse_args(argv)
    model = read_system(str(SYSTEMS / f"{args.circuit}.xml.xz"))
    theory = compile_circuit(model)
    circuit = circuit_of(theory)
    assert circuit is not None
    ours, base = MaxSatEngine(theory), PlainRc2Engine(theory)
    rng = random.Random(args.seed)
    outputs = [theory.index[o] for o in model.outputs if theory.index[o] in circuit.driver]
    done = 0
    while done < args.count:
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        faults = rng.sample(range(len(theory.components)), args.faults)
        values = circuit.simulate(inputs, flips={c: 1 for c in faults})
        nominal = circuit.simulate(inputs)
        if all(values[a] == nominal[a] for a in outputs):
            continue
        obs = {p: bool(inputs[theory.index[p]]) for p in model.inputs}
        obs.update({o: bool(values.get(theory.index[o], 0)) for o in model.outputs})
        t0 = time.perf_counter()
        result = ours.diagnose(obs, deadline=t0 + 30)
        seconds = time.perf_counter() - t0
        if int(result.stats["cardinality"]) < 3:
            continue
        t0 = time.perf_counter()
        baseline = base.diagnose(obs, deadline=t0 + args.baseline_seconds)
        base_seconds = time.perf_counter() - t0
        same = set(result.diagnoses) == set(baseline.diagnoses)
        print(
            f"{args.circuit} cardinality {result.stats['cardinality']} group {len(result.diagnoses)} "
            f"ours {seconds:.3f} s complete={result.complete} sat_calls={result.stats.get('sat_calls')} | "
            f"rc2 {len(baseline.diagnoses)} {base_seconds:.2f} s complete={baseline.complete} "
            f"agree={same if baseline.complete else '-'}",
            flush=True,
        )
        done += 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
