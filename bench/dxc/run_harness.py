"""Run the DXC'26 organisers' harness, unchanged, on mbd and on plain RC2, side by side.

Usage (from the repository root, on one core)::

    taskset -c 0 python bench/dxc/run_harness.py                 # shared + generated scenarios
    taskset -c 0 python bench/dxc/run_harness.py --set high      # the high-cardinality scenarios
    taskset -c 0 python bench/dxc/run_harness.py --circuits c432 c880 --out /tmp/h.json

The harness's files (``../shared/benchmarks/dxc-harness/``, read-only) are
copied to a scratch folder, as its SOURCE.md says, with the system catalogs
linked to ``data/weak/`` and the scenarios linked to ``scenarios/<circuit>/``;
a ``start.py`` there registers the two diagnosers of
``bench/dxc/harness_adapter.py`` with the harness's ``run_main`` and runs
``RunDiagnoser.py``'s AG benchmark (``--ag``: 1 s soft, 1.1 s hard limit per
scenario, normalised m_utl, a scenario over the limit scores 0).  Nothing of
the harness is modified or kept in this repository.

Scenario sets: ``standard`` takes, per circuit, the shared scenarios where
they exist (74182, 74L85, 74283, 74181, c432) and ``bench/dxc/scenarios``
otherwise; ``high`` takes ``bench/dxc/high`` (generated with 8-17 faults,
ground truth computed by mbd and checked independently, see
``bench/dxc/check_groups.py``; the harness scores those whose group is
written out explicitly).  The scratch folder is removed afterwards.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from mbd.repair.history import atomic_write_text

ROOT = Path(__file__).resolve().parents[2]

__all__ = ["CIRCUITS", "shared_dir", "main"]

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
HIGH_CIRCUITS = ("c499", "c880", "c1355", "c1908")


def shared_dir() -> Path:
    """The shared benchmarks folder (``MBD_BENCHMARKS``, else ``../shared/benchmarks``)."""
    return Path(os.environ.get("MBD_BENCHMARKS", ROOT / ".." / "shared" / "benchmarks")).resolve()


def _scenario_folder(circuit: str, which: str) -> Path | None:
    if which == "high":
        folder = ROOT / "bench" / "dxc" / "high" / circuit
    else:
        folder = shared_dir() / "dxc" / "scenarios" / circuit
        if not folder.is_dir():
            folder = ROOT / "bench" / "dxc" / "scenarios" / circuit
    return folder if folder.is_dir() else None


def _start_script(only: str | None) -> str:
    bench = str(Path(__file__).resolve().parent)
    pick = "DIAGNOSERS" if only is None else f"[d for d in DIAGNOSERS if d[0] == {only!r}]"
    return (
        "import sys\n"
        f"sys.path.insert(0, {bench!r})\n"
        "from RunDiagnoser import run_main\n"
        "from harness_adapter import DIAGNOSERS\n"
        f"run_main({pick})\n"
    )


def _read_results(path: Path) -> tuple[dict[str, dict[str, dict[str, str]]], dict[str, float]]:
    rows: dict[str, dict[str, dict[str, str]]] = {}
    finals: dict[str, float] = {}
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        for line in reader:
            if not line:
                continue
            if line[0] == "Diagnoser" and line[1] == "Final_Score":
                for rest in reader:
                    if rest:
                        finals[rest[0]] = float(rest[1])
                break
            rows.setdefault(line[0], {})[line[1]] = dict(zip(header, line))
    return rows, finals


def _calls(path: Path) -> dict[tuple[str, str], dict[str, float]]:
    """Per (diagnoser, circuit): calls, the largest wall time and the largest overshoot."""
    out: dict[tuple[str, str], dict[str, float]] = {}
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        entry = json.loads(line)
        key = (entry["diagnoser"], entry["system"].removesuffix(".xml"))
        row = out.setdefault(key, {"calls": 0, "max_seconds": 0.0, "max_over": -1.0, "incomplete": 0})
        row["calls"] += 1
        row["max_seconds"] = max(row["max_seconds"], entry["seconds"])
        row["max_over"] = max(row["max_over"], entry["seconds"] - entry["budget"])
        row["incomplete"] += 0 if entry["complete"] else 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=("standard", "high"), default="standard")
    parser.add_argument("--circuits", nargs="*")
    parser.add_argument("--out", default=None, help="JSON results (default bench/dxc/harness_<set>.json)")
    parser.add_argument("--calls", default=None, help="keep every call's record (JSON lines) here")
    parser.add_argument("--only", choices=("mbd", "plain RC2"), default=None, help="run one diagnoser")
    args = parser.parse_args(argv)
    harness = shared_dir() / "dxc-harness"
    systems = shared_dir() / "dxc" / "systems"
    if not (harness / "RunDiagnoser.py").is_file() or not systems.is_dir():
        print(f"error: the harness or the systems are missing under {shared_dir()}", file=sys.stderr)
        return 2
    circuits = args.circuits or list(HIGH_CIRCUITS if args.set == "high" else CIRCUITS)
    scratch = Path(tempfile.mkdtemp(prefix="dxc-harness-"))
    try:
        for source in harness.iterdir():
            if source.is_file():
                shutil.copy(source, scratch / source.name)
        (scratch / "data" / "weak").mkdir(parents=True)
        (scratch / "scenarios").mkdir()
        for circuit in circuits:
            folder = _scenario_folder(circuit, args.set)
            if folder is None:
                continue
            os.symlink(systems / f"{circuit}.xml", scratch / "data" / "weak" / f"{circuit}.xml")
            os.symlink(folder, scratch / "scenarios" / circuit)
        (scratch / "start.py").write_text(_start_script(args.only), encoding="utf-8")
        log = scratch / "calls.jsonl"
        results = scratch / "results.csv"
        env = dict(os.environ, MBD_HARNESS_LOG=str(log))
        command = [
            sys.executable,
            "start.py",
            "--ag",
            "--scenarios",
            str(scratch / "scenarios"),
            "--results",
            str(results),
        ]
        status = subprocess.call(command, cwd=scratch, env=env)
        if status != 0 or not results.is_file():
            print(f"error: the harness exited with status {status}", file=sys.stderr)
            return 1
        rows, finals = _read_results(results)
        calls = _calls(log)
        if args.calls and log.is_file():
            shutil.copy(log, args.calls)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    table = []
    print(
        "\n| circuit | gates | scored | skipped | mbd | mbd T/O | plain RC2 | RC2 T/O | mbd max call s "
        "| mbd max overshoot ms | RC2 max call s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for circuit in circuits:
        ours = rows.get("mbd", {}).get(circuit)
        base = rows.get("plain RC2", {}).get(circuit)
        if ours is None:
            continue
        mine = calls.get(("mbd", circuit), {})
        theirs = calls.get(("plain RC2", circuit), {})
        entry = {
            "circuit": circuit,
            "gates": int(ours["Gates"]),
            "scored": int(ours["Evaluated"]),
            "skipped": int(ours["Skipped"]),
            "mbd": float(ours["Avg_m_utl"]),
            "mbd_timeouts": int(ours["DA_Timeouts"]),
            "rc2": float(base["Avg_m_utl"]) if base else None,
            "rc2_timeouts": int(base["DA_Timeouts"]) if base else None,
            "mbd_calls": mine,
            "rc2_calls": theirs,
        }
        table.append(entry)
        print(
            f"| {circuit} | {entry['gates']} | {entry['scored']} | {entry['skipped']} | {entry['mbd']:.4f} "
            f"| {entry['mbd_timeouts']} | {entry['rc2'] if entry['rc2'] is None else format(entry['rc2'], '.4f')} "
            f"| {entry['rc2_timeouts']} | {mine.get('max_seconds', 0):.3f} "
            f"| {1000 * mine.get('max_over', 0):.1f} | {theirs.get('max_seconds', 0):.3f} |"
        )
    print(f"\nweighted: mbd {finals.get('mbd', 0):.4f}, plain RC2 {finals.get('plain RC2', 0):.4f}")
    out = Path(args.out) if args.out else ROOT / "bench" / "dxc" / f"harness_{args.set}.json"
    payload = {"set": args.set, "circuits": table, "weighted": finals}
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(payload, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
