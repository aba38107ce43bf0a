"""Generate DXC scenarios (with exhaustive ground truth) for the circuits without shared ones.

Usage (from the repository root)::

    python bench/dxc/generate.py                 # every circuit below, into bench/dxc/scenarios/
    python bench/dxc/generate.py --circuits c880 --count 20 --seed 26
    python bench/dxc/generate.py --circuits c499 c880 c1355 --count 5 --cards 3 --min-card 3 \
        --seed 27 --first 20 --budget 3e8         # the triple-fault series
    python bench/dxc/generate.py --high           # 8-17 faults on c499 c880 c1355 c1908, bench/dxc/high/

Each scenario injects k faults (k cycles through ``--cards``; output inverted)
at random gates under random inputs, is kept only when some output shows the
fault, and carries the complete minimum-cardinality ambiguity group found by
:func:`mbd.circuits.scenarios.exhaustive_group` (simulation only, no SAT).
Draws whose ground truth would cost more than ``--budget`` gate evaluations
are skipped, deterministically.  Files are written atomically.

``--high`` writes the high-cardinality set instead: 8-17 injected faults
(cycling) and a minimum cardinality of at least 5 (``--min-card``), where
exhaustive search is out of reach (the organisers' own
generator gave up on such scenarios: ``ambiguityGroup ... TIMEOUT``).  Their
ground truth is mbd's complete minimum-cardinality group, computed with a
generous limit (``--truth-seconds``) and checked independently by
``bench/dxc/check_groups.py``.  Each scenario gets a ``.group.json`` beside it
(the group in compact form: exact size and products); its ``.scn`` lists the
group when it has at most ``--explicit`` diagnoses (so the organisers'
harness scores it) and says ``{ TIMEOUT }`` otherwise, or when the group was
not complete within the limit.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import mbd  # noqa: E402
from mbd.circuits.netlist import circuit_of  # noqa: E402
from mbd.circuits.scenarios import GeneratedScenario, generate_scenarios, scenario_text  # noqa: E402
from mbd.models.dxc import read_system  # noqa: E402

__all__ = ["GENERATED_CIRCUITS", "HIGH_CIRCUITS", "main"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"
OUT = ROOT / "bench" / "dxc" / "scenarios"
HIGH_OUT = ROOT / "bench" / "dxc" / "high"
HIGH_CIRCUITS = ("c499", "c880", "c1355", "c1908")
HIGH_FAULTS = tuple(range(8, 18))
#: circuit -> injected cardinalities to cycle through
GENERATED_CIRCUITS: dict[str, tuple[int, ...]] = {
    "c17": (1, 2),
    "c499": (1, 2, 3),
    "c880": (1, 2, 3),
    "c1355": (1, 2, 3),
    "c1908": (1, 2, 3),
    "c2670": (1, 2, 3),
    "c3540": (1, 2, 3),
    "c5315": (1, 2, 3),
    "c6288": (1, 2),
    "c7552": (1, 2, 3),
}


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(handle, "w", encoding="utf-8") as stream:
        stream.write(text)
    os.replace(temp, path)


def _port_order(ports: list[str]) -> list[str]:
    def key(name: str) -> tuple[int, int]:
        digits = "".join(ch for ch in name if ch.isdigit())
        return (0 if name.startswith("i") else 1, int(digits) if digits else 0)

    return sorted(ports, key=key)


def generate_high(
    circuit: str, count: int, seed: int, truth_seconds: float, explicit: int, min_card: int, max_draws: int = 2000
) -> None:
    """``count`` scenarios with 8-17 injected faults, mbd's group as truth (see the module doc)."""
    path = str(SYSTEMS / f"{circuit}.xml.xz")
    model = read_system(path)
    diagnoser = mbd.Diagnoser(mbd.load_model(path))
    theory = diagnoser.theory
    circuit_net = circuit_of(theory)
    assert circuit_net is not None
    rng = random.Random(seed)
    ports = _port_order([*model.inputs, *model.outputs])
    gates = list(model.components)
    driven = [theory.index[p] for p in model.outputs if theory.index.get(p) in circuit_net.driver]
    made = draws = 0
    low = masked = 0
    while made < count:
        draws += 1
        if draws > max_draws:
            print(
                f"{circuit}: stopped after {max_draws} draws, {made} kept ({masked} masked, {low} with "
                f"a minimum cardinality below {min_card})",
                flush=True,
            )
            return
        k = HIGH_FAULTS[made % len(HIGH_FAULTS)]
        inputs = {theory.index[p]: rng.getrandbits(1) for p in model.inputs}
        faults = sorted(rng.sample(gates, k), key=lambda g: (len(g), g))
        nominal = circuit_net.simulate(inputs)
        faulty = circuit_net.simulate(inputs, flips={theory.component_index[g]: 1 for g in faults})
        if all(nominal[a] == faulty[a] for a in driven):
            masked += 1
            continue

        def reading(values: dict[int, int], port: str) -> bool:
            atom = theory.index[port]
            return bool(values.get(atom, inputs.get(atom, 0)))

        observed = {p: reading(faulty, p) for p in ports}
        if diagnoser.diagnose(observed, max_card=min_card - 1, timeout=truth_seconds).size:
            low += 1  # a smaller diagnosis exists: not a high-cardinality scenario
            continue
        started = time.perf_counter()
        result = diagnoser.diagnose(observed, timeout=truth_seconds)
        seconds = time.perf_counter() - started
        name = f"{circuit}.{made:03d}"
        card = int(result.stats["cardinality"])
        if card < min_card:
            low += 1
            continue
        listed = result.complete and result.size <= explicit
        truth = [frozenset(d) for d in result.diagnoses] if listed else []
        scenario = GeneratedScenario(
            name=name,
            nominal={p: reading(nominal, p) for p in ports},
            faults=faults,
            observed=observed,
            truth=truth,
            min_card=card,
            gates=len(gates),
        )
        text = scenario_text(scenario) if listed else _timeout_text(scenario, result.size)
        folder = HIGH_OUT / circuit
        _write(folder / f"{name}.scn", text)
        _write(
            folder / f"{name}.group.json",
            json.dumps(
                {
                    "scenario": f"{name}.scn",
                    "faults": faults,
                    "min_cardinality": card,
                    "size": result.size,
                    "complete": result.complete,
                    "seconds": round(seconds, 4),
                    "listed": listed,
                    "groups": result.groups,
                },
                indent=None,
            )
            + "\n",
        )
        print(
            f"{name}: {k} faults, minimum cardinality {card}, {result.size} diagnoses in "
            f"{len(result.groups)} products, {seconds:.2f} s{'' if result.complete else ' INCOMPLETE'}",
            flush=True,
        )
        made += 1


def _timeout_text(s: GeneratedScenario, size: int) -> str:
    """A scenario whose group is too large to list (or not complete): ``{ TIMEOUT }``."""

    def sensors(values: dict[str, bool]) -> str:
        return ", ".join(f"{k} = {'true' if v else 'false'}" for k, v in values.items())

    faults = ", ".join(f"{g} = faulty" for g in s.faults)
    return (
        f"sensors @0 {{ {sensors(s.nominal)} }};\n"
        f"faultInjection @5000 isInjection = true, fault = {{ {faults} }}, parameters = {{}};\n"
        f"sensors @6000 {{ {sensors(s.observed)} }};\n"
        f"ambiguityGroup @7000 size = {size}, minCardinality = {s.min_card}, diagnoses = {{ TIMEOUT }};\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuits", nargs="*", default=None)
    parser.add_argument("--count", type=int, default=None, help="per circuit (default 20; --high 10)")
    parser.add_argument("--seed", type=int, default=None, help="default 26; --high 31")
    parser.add_argument("--budget", type=float, default=2e7, help="gate evaluations per ground truth")
    parser.add_argument("--cards", type=int, nargs="*", help="injected fault counts (default per circuit)")
    parser.add_argument(
        "--min-card", type=int, default=0, help="keep only this minimum cardinality or more (--high: default 5)"
    )
    parser.add_argument("--first", type=int, default=0, help="number of the first file written")
    parser.add_argument("--high", action="store_true", help="the 8-17-fault set into bench/dxc/high/")
    parser.add_argument("--truth-seconds", type=float, default=60.0, help="limit for a --high group")
    parser.add_argument(
        "--explicit", type=int, default=2000, help="list a --high group in the .scn up to this many diagnoses"
    )
    args = parser.parse_args(argv)
    if args.high:
        for circuit in args.circuits or HIGH_CIRCUITS:
            generate_high(
                circuit,
                args.count or 10,
                31 if args.seed is None else args.seed,
                args.truth_seconds,
                args.explicit,
                args.min_card or 5,
            )
        return 0
    args.circuits = args.circuits or list(GENERATED_CIRCUITS)
    args.count = args.count or 20
    args.seed = 26 if args.seed is None else args.seed
    for circuit in args.circuits:
        started = time.perf_counter()
        model = read_system(str(SYSTEMS / f"{circuit}.xml.xz"))
        cards = tuple(args.cards) if args.cards else GENERATED_CIRCUITS.get(circuit, (1, 2))
        scenarios = generate_scenarios(
            model, args.count, seed=args.seed, cards=cards, budget=int(args.budget), min_card=args.min_card
        )
        for number, scenario in enumerate(scenarios, start=args.first):
            _write(OUT / circuit / f"{circuit}.{number:03d}.scn", scenario_text(scenario))
        sizes = [s.min_card for s in scenarios]
        print(
            f"{circuit}: {len(scenarios)} scenarios, min cardinalities {sizes}, {time.perf_counter() - started:.1f} s",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
