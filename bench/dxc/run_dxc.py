"""The DXC'26 synthetic-track table: normalised m_utl per circuit, 1 s per scenario.

Usage (from the repository root)::

    python bench/dxc/run_dxc.py                       # all circuits, writes bench/dxc/results.json
    python bench/dxc/run_dxc.py --circuits c432 74181 --timeout 1 --out /tmp/dxc.json

For each circuit the system is compiled once and both engines are built once
(the harness gives a diagnoser its system first, then scenarios): ``maxsat``
(:class:`mbd.search.maxsat.MaxSatEngine`) and the peer baseline ``rc2-plain``
(:class:`mbd.search.maxsat.PlainRc2Engine`).  Each scenario gets a deadline of
``--timeout`` seconds; the answer found by then is scored against the
scenario's ambiguity group with the normalised m_utl
(:mod:`mbd.circuits.scoring`).  Scenarios whose ground truth is TIMEOUT are run
but not scored.  Scenarios come from ``benchmarks/dxc/scenarios`` (the published ones) where
they exist and from ``bench/dxc/scenarios`` (generated, seed fixed, exhaustive
ground truth) for the other circuits.  The process should run on one core
(``taskset -c 0``); the engines are single-threaded.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mbd.circuits.netlist import compile_circuit  # noqa: E402
from mbd.circuits.scoring import normalised_m_utl  # noqa: E402
from mbd.models.dxc import read_scenario_file, read_system  # noqa: E402
from mbd.repair.history import atomic_write_text  # noqa: E402
from mbd.search.maxsat import MaxSatEngine, PlainRc2Engine  # noqa: E402

__all__ = ["CIRCUITS", "scenario_files", "run_circuit", "main"]

VENDORED = ROOT / "benchmarks" / "dxc"
GENERATED = ROOT / "bench" / "dxc" / "scenarios"
CIRCUITS = (
    "74182",
    "74L85",
    "74283",
    "74181",
    "c432",
    "c499",
    "c880",
    "c1355",
    "c1908",
    "c2670",
    "c3540",
    "c5315",
    "c6288",
    "c7552",
)


def scenario_files(circuit: str) -> tuple[str, list[Path]]:
    """Where the circuit's scenarios come from ("shared" or "generated") and the files."""
    shared = sorted((VENDORED / "scenarios" / circuit).glob("*.scn"))
    if shared:
        return "shared", shared
    return "generated", sorted((GENERATED / circuit).glob("*.scn"))


def run_circuit(circuit: str, timeout: float, baseline: bool = True) -> dict[str, object]:
    """Run both engines on every scenario of one circuit; the per-circuit row."""
    started = time.perf_counter()
    model = read_system(str(VENDORED / "systems" / f"{circuit}.xml.xz"))
    theory = compile_circuit(model)
    ours = MaxSatEngine(theory)
    compile_seconds = time.perf_counter() - started
    base = PlainRc2Engine(theory) if baseline else None
    gates = len(model.components)
    origin, files = scenario_files(circuit)
    rows = []
    for path in files:
        scenario = read_scenario_file(str(path))
        observations = scenario.observations
        row: dict[str, object] = {"scenario": path.name}
        answers: dict[str, set[frozenset[str]]] = {}
        for label, engine in (("maxsat", ours), ("rc2", base)):
            if engine is None:
                continue
            t0 = time.perf_counter()
            result = engine.diagnose(observations, deadline=t0 + timeout)
            seconds = time.perf_counter() - t0
            names = [sorted(theory.components[c] for c in d) for d in result.diagnoses]
            answers[label] = {frozenset(n) for n in names}
            row[f"{label}_seconds"] = seconds
            row[f"{label}_complete"] = result.complete and seconds <= timeout
            row[f"{label}_size"] = len(names)
            truth = scenario.truth
            if truth is not None and not truth.timeout:
                answer = names if seconds <= timeout else []
                row[f"{label}_score"] = normalised_m_utl(answer, list(truth.diagnoses), gates)
                row[f"{label}_exact"] = {frozenset(n) for n in answer} == set(truth.diagnoses)
        if row.get("maxsat_complete") and row.get("rc2_complete"):
            row["agrees_with_rc2"] = answers["maxsat"] == answers["rc2"]
        rows.append(row)

    def mean(key: str) -> float | None:
        values = [float(r[key]) for r in rows if key in r]  # type: ignore[arg-type]
        return sum(values) / len(values) if values else None

    scored = [r for r in rows if "maxsat_score" in r]
    ours_total = sum(float(r["maxsat_seconds"]) for r in rows)  # type: ignore[arg-type]
    base_total = sum(float(r.get("rc2_seconds", 0.0)) for r in rows)  # type: ignore[arg-type]
    return {
        "circuit": circuit,
        "gates": gates,
        "origin": origin,
        "scenarios": len(rows),
        "scored": len(scored),
        "compile_seconds": compile_seconds,
        "maxsat_m_utl": mean("maxsat_score"),
        "rc2_m_utl": mean("rc2_score"),
        "maxsat_exact": sum(1 for r in scored if r["maxsat_exact"]),
        "agrees_with_rc2": sum(1 for r in rows if r.get("agrees_with_rc2")),
        "both_complete": sum(1 for r in rows if "agrees_with_rc2" in r),
        "maxsat_mean_seconds": mean("maxsat_seconds"),
        "maxsat_max_seconds": max((float(r["maxsat_seconds"]) for r in rows), default=0.0),  # type: ignore[arg-type]
        "maxsat_over_time": sum(1 for r in rows if not r["maxsat_complete"]),
        "rc2_mean_seconds": mean("rc2_seconds"),
        "rc2_over_time": sum(1 for r in rows if not r.get("rc2_complete", True)),
        "time_ratio": (ours_total / base_total) if base_total else None,
        "rows": rows,
    }


def _fmt(value: object, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuits", nargs="*", default=list(CIRCUITS))
    parser.add_argument("--timeout", type=float, default=1.0, help="seconds per scenario (default 1)")
    parser.add_argument("--out", default=str(ROOT / "bench" / "dxc" / "results.json"))
    parser.add_argument("--no-baseline", action="store_true", help="skip the plain RC2 baseline")
    args = parser.parse_args(argv)
    table = []
    header = (
        f"{'circuit':8} {'gates':>5} {'from':9} {'scn':>4} {'scored':>6} {'m_utl':>7} "
        f"{'exact':>5} {'mean s':>8} {'max s':>7} {'late':>4} {'rc2 m_utl':>9} {'rc2 s':>8} "
        f"{'rc2 late':>8} {'ours/rc2':>8} {'=rc2':>7}"
    )
    print(header)
    for circuit in args.circuits:
        row = run_circuit(circuit, args.timeout, baseline=not args.no_baseline)
        table.append(row)
        print(
            f"{circuit:8} {row['gates']:>5} {row['origin']:9} {row['scenarios']:>4} {row['scored']:>6} "
            f"{_fmt(row['maxsat_m_utl']):>7} {row['maxsat_exact']:>5} "
            f"{_fmt(row['maxsat_mean_seconds']):>8} {_fmt(row['maxsat_max_seconds'], 3):>7} "
            f"{row['maxsat_over_time']:>4} {_fmt(row['rc2_m_utl']):>9} {_fmt(row['rc2_mean_seconds']):>8} "
            f"{row['rc2_over_time']:>8} {_fmt(row['time_ratio'], 3):>8} "
            f"{row['agrees_with_rc2']:>3}/{row['both_complete']:<3}",
            flush=True,
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"timeout": args.timeout, "circuits": table}
    atomic_write_text(out, json.dumps(payload, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
