"""Generate DXC scenarios (with exhaustive ground truth) for the circuits without shared ones.

Usage (from the repository root)::

    python bench/dxc/generate.py                 # every circuit below, into bench/dxc/scenarios/
    python bench/dxc/generate.py --circuits c880 --count 20 --seed 26
    python bench/dxc/generate.py --circuits c499 c880 c1355 --count 5 --cards 3 --min-card 3 \
        --seed 27 --first 20 --budget 3e8         # the triple-fault series

Each scenario injects k faults (k cycles through ``--cards``; output inverted)
at random gates under random inputs, is kept only when some output shows the
fault, and carries the complete minimum-cardinality ambiguity group found by
:func:`mbd.circuits.scenarios.exhaustive_group` (simulation only, no SAT).
Draws whose ground truth would cost more than ``--budget`` gate evaluations
are skipped, deterministically.  Files are written atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mbd.circuits.scenarios import generate_scenarios, scenario_text  # noqa: E402
from mbd.formats.dxc import read_system  # noqa: E402

__all__ = ["GENERATED_CIRCUITS", "main"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"
OUT = ROOT / "bench" / "dxc" / "scenarios"
#: circuit -> injected cardinalities to cycle through
GENERATED_CIRCUITS: dict[str, tuple[int, ...]] = {
    "c17": (1, 2), "c499": (1, 2, 3), "c880": (1, 2, 3), "c1355": (1, 2, 3), "c1908": (1, 2, 3),
    "c2670": (1, 2, 3), "c3540": (1, 2, 3), "c5315": (1, 2, 3), "c6288": (1, 2), "c7552": (1, 2, 3),
}


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(handle, "w", encoding="utf-8") as stream:
        stream.write(text)
    os.replace(temp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuits", nargs="*", default=list(GENERATED_CIRCUITS))
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--seed", type=int, default=26)
    parser.add_argument("--budget", type=float, default=2e7, help="gate evaluations per ground truth")
    parser.add_argument("--cards", type=int, nargs="*", help="injected fault counts (default per circuit)")
    parser.add_argument("--min-card", type=int, default=0, help="keep only this minimum cardinality or more")
    parser.add_argument("--first", type=int, default=0, help="number of the first file written")
    args = parser.parse_args(argv)
    for circuit in args.circuits:
        started = time.perf_counter()
        model = read_system(str(SYSTEMS / f"{circuit}.xml.xz"))
        cards = tuple(args.cards) if args.cards else GENERATED_CIRCUITS.get(circuit, (1, 2))
        scenarios = generate_scenarios(model, args.count, seed=args.seed, cards=cards,
                                       budget=int(args.budget), min_card=args.min_card)
        for number, scenario in enumerate(scenarios, start=args.first):
            _write(OUT / circuit / f"{circuit}.{number:03d}.scn", scenario_text(scenario))
        sizes = [s.min_card for s in scenarios]
        print(f"{circuit}: {len(scenarios)} scenarios, min cardinalities {sizes}, "
              f"{time.perf_counter() - started:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
