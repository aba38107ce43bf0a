"""Independent checks of the high-cardinality ground truth (``bench/dxc/high``).

Usage (from the repository root)::

    python bench/dxc/check_groups.py                        # every scenario of bench/dxc/high
    python bench/dxc/check_groups.py --circuits c880 --enumerate-seconds 30

Nothing here is mbd's: the netlist comes from the organisers' own parser
(``DiagnosisSystemClass`` of ``../shared/benchmarks/dxc-harness``), the
clauses from a Tseitin encoding written here (weak fault model:
``AB(g) or out = f(ins)``), the cardinality constraint from python-sat's
sequential counter (mbd uses a totalizer), the simulation from a bit-parallel
loop over the organisers' gate list.  For each scenario and its compact group
(``.group.json``: products of choices, exact size):

1. *minimum*: SD + OBS + ``sum AB <= k - 1`` is unsatisfiable, so no
   diagnosis is smaller than k;
2. *consistent*: every diagnosis of the group (or, above ``--simulate-limit``,
   a uniform random sample of that many) reproduces every observation with
   its gates' outputs inverted, which is a model of SD + OBS + AB(D) +
   not AB(rest); and a sample is also checked by SAT on the separate
   encoding.  With 1, each is a minimum-cardinality diagnosis;
3. *count*: a second method, blocking-clause enumeration of the models of
   SD + OBS + ``sum AB <= k`` on the separate encoding, within
   ``--enumerate-seconds``; every diagnosis it finds must be in the group, and
   when it finishes its count must equal the group's size.

Prints one line per scenario and writes ``bench/dxc/high/checks.json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import random
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

from pysat.card import CardEnc, EncType
from pysat.solvers import Solver

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("MBD_BENCHMARKS", ROOT / ".." / "shared" / "benchmarks"))
HIGH = ROOT / "bench" / "dxc" / "high"

__all__ = ["Encoding", "main"]


def _harness_parser() -> Any:
    sys.path.insert(0, str(SHARED / "dxc-harness"))
    from DiagnosisSystemClass import DiagnosisSystemClass  # type: ignore[import-not-found]

    return DiagnosisSystemClass


def _read_scn_sensors(path: Path) -> dict[str, bool]:
    last: dict[str, bool] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if line.startswith("sensors"):
            body = line[line.index("{") + 1 : line.index("}")]
            last = {}
            for pair in body.split(","):
                key, _, value = pair.partition("=")
                if key.strip():
                    last[key.strip()] = value.strip() == "true"
    return last


class Encoding:
    """The organisers' gate list as clauses and as a bit-parallel simulator."""

    def __init__(self, catalog: Path) -> None:
        system = _harness_parser()()
        system.newModelFile(str(catalog))
        self.gates: list[tuple[str, str, list[str], str]] = list(system.gates)
        self.inputs: list[str] = list(system.inputs)
        self.outputs: list[str] = list(system.outputs)
        self.var: dict[str, int] = {}
        self.ab: dict[str, int] = {}
        self.clauses: list[list[int]] = []
        for name, kind, ins, out in self.gates:
            a = self.ab[name] = self._new(f"AB:{name}")
            self._gate(a, kind, [self._signal(s) for s in ins], self._signal(out))

    def _new(self, key: str) -> int:
        self.var[key] = len(self.var) + 1
        return self.var[key]

    def _signal(self, name: str) -> int:
        return self.var.get(name) or self._new(name)

    def _gate(self, a: int, kind: str, ins: list[int], out: int) -> None:
        base = kind.rstrip("0123456789")
        negate = base in ("nand", "nor", "inverter", "not")
        o = -out if negate else out
        if base in ("and", "nand"):
            self.clauses += [[a, -o, x] for x in ins] + [[a, o] + [-x for x in ins]]
        elif base in ("or", "nor"):
            self.clauses += [[a, o, -x] for x in ins] + [[a, -o] + ins]
        elif base == "xor":
            x, y = ins
            self.clauses += [[a, -o, x, y], [a, -o, -x, -y], [a, o, -x, y], [a, o, x, -y]]
        elif base in ("inverter", "not", "buffer", "buf"):
            self.clauses += [[a, -o, ins[0]], [a, o, -ins[0]]]
        else:
            raise ValueError(f"gate type {kind!r}")

    def observation(self, sensors: dict[str, bool]) -> list[int]:
        return [self.var[k] if v else -self.var[k] for k, v in sensors.items() if k in self.var]

    def simulate_flips(self, sensors: dict[str, bool], lanes: list[tuple[str, ...]]) -> int:
        """Lanes (bit mask) whose gates, inverted, reproduce every observed output."""
        width = len(lanes)
        full = (1 << width) - 1
        flip: dict[str, int] = {}
        for lane, diagnosis in enumerate(lanes):
            for gate in diagnosis:
                flip[gate] = flip.get(gate, 0) | 1 << lane
        values: dict[str, int] = {s: (full if sensors[s] else 0) for s in self.inputs if s in sensors}
        for name, kind, ins, out in self.gates:
            words = [values.get(s, 0) for s in ins]
            base = kind.rstrip("0123456789")
            if base in ("and", "nand"):
                v = full
                for w in words:
                    v &= w
            elif base in ("or", "nor"):
                v = 0
                for w in words:
                    v |= w
            elif base == "xor":
                v = words[0] ^ words[1]
            else:
                v = words[0]
            if base in ("nand", "nor", "inverter", "not"):
                v ^= full
            values[out] = v ^ flip.get(name, 0)
        ok = full
        for o in self.outputs:
            if o in sensors and o in values:
                ok &= values[o] if sensors[o] else ~values[o] & full
        return ok


def _picks(groups: list[list[list[str]]]) -> Iterator[tuple[str, ...]]:
    for product in groups:
        yield from itertools.product(*product)


def _sample(groups: list[list[list[str]]], count: int, rng: random.Random) -> list[tuple[str, ...]]:
    """``count`` diagnoses drawn uniformly from the group (with repetition)."""
    sizes = [math.prod(len(c) for c in p) for p in groups]
    chosen = rng.choices(range(len(groups)), weights=sizes, k=count)
    return [tuple(rng.choice(choice) for choice in groups[i]) for i in chosen]


def _member_index(groups: list[list[list[str]]]) -> dict[str, list[tuple[int, int]]]:
    where: dict[str, list[tuple[int, int]]] = {}
    for p, product in enumerate(groups):
        for i, choice in enumerate(product):
            for name in choice:
                where.setdefault(name, []).append((p, i))
    return where


def _in_group(
    diagnosis: frozenset[str], groups: list[list[list[str]]], where: dict[str, list[tuple[int, int]]]
) -> bool:
    """True when some product holds exactly one member of the diagnosis per choice."""
    counts: dict[int, set[int]] = {}
    for name in diagnosis:
        for p, i in where.get(name, ()):
            counts.setdefault(p, set()).add(i)
    return any(len(positions) == len(groups[p]) == len(diagnosis) for p, positions in counts.items())


def check(scenario: Path, enumerate_seconds: float, simulate_limit: int, sat_sample: int) -> dict[str, Any]:
    record = json.loads(scenario.with_suffix(".group.json").read_text(encoding="utf-8"))
    circuit = scenario.name.split(".")[0]
    enc = Encoding(SHARED / "dxc" / "systems" / f"{circuit}.xml")
    sensors = _read_scn_sensors(scenario)
    obs = enc.observation(sensors)
    k = int(record["min_cardinality"])
    groups: list[list[list[str]]] = record["groups"]
    size = int(record["size"])
    out: dict[str, Any] = {
        "scenario": scenario.name,
        "min_cardinality": k,
        "size": size,
        "products": len(groups),
        "mbd_seconds": record["seconds"],
        "mbd_complete": record["complete"],
    }
    abs_ = [enc.ab[g] for g, _, _, _ in enc.gates]
    top = len(enc.var)
    t0 = time.perf_counter()
    # 1. minimum: nothing of cardinality k - 1
    below = CardEnc.atmost(lits=abs_, bound=k - 1, top_id=top, encoding=EncType.seqcounter)
    with Solver(name="minisat22", bootstrap_with=enc.clauses + below.clauses) as solver:
        out["minimum_proved"] = solver.solve(assumptions=obs) is False
    # 2. consistent: every diagnosis (or a sample) by flip simulation, a sample by SAT
    rng = random.Random(7)
    if size <= simulate_limit:
        lanes = list(_picks(groups))
        out["simulated"] = "all"
    else:
        lanes = _sample(groups, simulate_limit, rng)
        out["simulated"] = f"sample of {simulate_limit}"
    ok_all = True
    for start in range(0, len(lanes), 1 << 16):
        chunk = lanes[start : start + (1 << 16)]
        ok_all &= enc.simulate_flips(sensors, chunk) == (1 << len(chunk)) - 1
        ok_all &= all(len(set(d)) == k for d in chunk)
    out["consistent_by_simulation"] = ok_all
    sat_ok = True
    with Solver(name="minisat22", bootstrap_with=enc.clauses) as solver:
        for diagnosis in _sample(groups, min(sat_sample, size), rng):
            members = set(diagnosis)
            assumptions = obs + [a if g in members else -a for g, a in enc.ab.items()]
            sat_ok &= bool(solver.solve(assumptions=assumptions))
    out["consistent_by_sat_sample"] = sat_ok
    # 3. count by blocking-clause enumeration
    upto = CardEnc.atmost(lits=abs_, bound=k, top_id=top, encoding=EncType.seqcounter)
    where = _member_index(groups)
    found = 0
    outside = 0
    finished = False
    deadline = time.perf_counter() + enumerate_seconds
    names = {a: g for g, a in enc.ab.items()}
    with Solver(name="minisat22", bootstrap_with=enc.clauses + upto.clauses) as solver:
        while time.perf_counter() < deadline:
            if not solver.solve(assumptions=obs):
                finished = True
                break
            model = solver.get_model()
            true_ab = [a for a in abs_ if model[a - 1] > 0]
            found += 1
            if not _in_group(frozenset(names[a] for a in true_ab), groups, where):
                outside += 1
            solver.add_clause([-a for a in true_ab])
    out["enumerated"] = found
    out["enumeration_finished"] = finished
    out["enumerated_outside_group"] = outside
    out["count_confirmed"] = finished and found == size
    out["check_seconds"] = round(time.perf_counter() - t0, 2)
    out["ok"] = out["minimum_proved"] and ok_all and sat_ok and outside == 0 and (not finished or found == size)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuits", nargs="*", default=None)
    parser.add_argument("--enumerate-seconds", type=float, default=20.0)
    parser.add_argument("--simulate-limit", type=int, default=200_000)
    parser.add_argument("--sat-sample", type=int, default=100)
    parser.add_argument("--out", default=str(HIGH / "checks.json"))
    args = parser.parse_args(argv)
    scenarios = sorted(HIGH.glob("*/*.scn"))
    if args.circuits:
        scenarios = [s for s in scenarios if s.name.split(".")[0] in args.circuits]
    results = []
    for scenario in scenarios:
        row = check(scenario, args.enumerate_seconds, args.simulate_limit, args.sat_sample)
        results.append(row)
        print(
            f"{row['scenario']}: k={row['min_cardinality']} size={row['size']} ok={row['ok']} "
            f"min={row['minimum_proved']} sim={row['consistent_by_simulation']} ({row['simulated']}) "
            f"sat={row['consistent_by_sat_sample']} enumerated={row['enumerated']}"
            f"{' (all)' if row['enumeration_finished'] else ''} outside={row['enumerated_outside_group']}",
            flush=True,
        )
    out = Path(args.out)
    handle, temp = tempfile.mkstemp(dir=out.parent, prefix=out.name, suffix=".tmp")
    with os.fdopen(handle, "w", encoding="utf-8") as stream:
        json.dump(results, stream, indent=1)
    os.replace(temp, out)
    bad = [r["scenario"] for r in results if not r["ok"]]
    print(
        f"{len(results) - len(bad)}/{len(results)} scenarios pass every check"
        + (f"; failing: {', '.join(bad)}" if bad else "")
    )
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
