"""Probing the DXC circuits: how many measurements of internal wires isolate the fault.

Usage (from the repository root)::

    python bench/dxc/probes.py [--circuits 74181 74182 74283 74L85 c432] [--limit N] [--seed S]

For every shipped scenario (``benchmarks/dxc/scenarios``), the diagnoser starts from
the scenario's observation (its last ``sensors`` line) and probes, one wire at a
time, until one minimum-cardinality diagnosis is left (or :data:`MAX_PROBES`).  A
probe is a simulated measurement: the circuit is simulated under the scenario's
inputs with its injected faulty gates' outputs inverted (the DXC generator's fault;
when inverting does not reproduce the observed outputs, each faulty gate stuck at 0
or 1 is tried, and a scenario with no such behaviour is left out), and the wire's
value in that simulation is the answer.  Two ways to choose the wire:

- ``entropy``: the unobserved wire of least expected entropy over the diagnoses
  (:meth:`mbd.Diagnoser.next_observations`, GDE's rule), priors all equal;
- ``random``: a wire drawn uniformly among the unobserved ones (seeded).

Prints one line per circuit: scenarios, the mean and largest number of probes for
each choice, how many ended on the injected fault, and the load average.
"""

from __future__ import annotations

import argparse
import itertools
import os
import random
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import mbd  # noqa: E402
from mbd.circuits.netlist import Circuit, circuit_of  # noqa: E402
from mbd.models.dxc import read_scenario_file  # noqa: E402
from mbd.ranking.observable import is_internal  # noqa: E402

__all__ = ["main", "MAX_PROBES"]

SYSTEMS = ROOT / "benchmarks" / "dxc" / "systems"
SCENARIOS = ROOT / "benchmarks" / "dxc" / "scenarios"
MAX_PROBES = 40


def behaviour(
    circuit: Circuit, theory: mbd.Theory, observations: dict[str, bool], faulty: list[int]
) -> dict[str, bool] | None:
    """Every net's value under one behaviour of the faulty gates that reproduces the observations."""
    index = theory.index
    inputs = {a: int(observations[theory.atoms[a]]) for a in circuit.primary_inputs if theory.atoms[a] in observations}
    choices = [("flip",)] + [("stuck", v) for v in itertools.product((0, 1), repeat=len(faulty))]
    for choice in choices:
        if choice[0] == "flip":
            values = circuit.simulate(inputs, flips={c: 1 for c in faulty})
        else:
            values = circuit.simulate(inputs, forced={c: (1, v) for c, v in zip(faulty, choice[1])})
        if all(values.get(index[name], int(value)) == int(value) for name, value in observations.items()):
            return {theory.atoms[a]: bool(v) for a, v in values.items()}
    return None


def probe_run(
    diagnoser: mbd.Diagnoser,
    truth: dict[str, bool],
    observations: dict[str, bool],
    wires: list[str],
    choose: str,
    rng: random.Random,
) -> tuple[int, frozenset[str]]:
    known = dict(observations)
    probes = 0
    while True:
        result = diagnoser.diagnose(known, validated=True)
        if result.size <= 1 or probes >= MAX_PROBES:
            final = frozenset(result.diagnoses[0]) if result.size == 1 else frozenset()
            return probes, final
        open_wires = [w for w in wires if w not in known]
        if not open_wires:
            return probes, frozenset()
        if choose == "entropy":
            diagnoser.rank(result, known, coverage=False)
            atom = diagnoser.next_observations(result, known, open_wires)[0].atom
        else:
            atom = rng.choice(open_wires)
        known[atom] = truth[atom]
        probes += 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circuits", nargs="*", default=["74181", "74182", "74283", "74L85", "c432"])
    parser.add_argument("--limit", type=int, default=None, help="at most N scenarios per circuit")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    print(
        f"{'circuit':8s} {'scen':>4s} {'entropy mean':>12s} {'max':>4s} {'random mean':>11s} {'max':>4s}"
        f" {'isolated (e/r)':>14s} {'s/scenario':>10s}  load"
    )
    for name in args.circuits:
        model = mbd.load_model(SYSTEMS / f"{name}.xml.xz")
        diagnoser = mbd.Diagnoser(model)
        theory = diagnoser.theory
        circuit = circuit_of(theory)
        assert circuit is not None
        diagnoser.priors = {c: 0.001 for c in theory.components}
        wires = [a for a in theory.atoms[1:] if not is_internal(a)]
        counts: dict[str, list[int]] = {"entropy": [], "random": []}
        exact = {"entropy": 0, "random": 0}
        rng = random.Random(args.seed)
        started = time.perf_counter()
        files = sorted((SCENARIOS / name).glob("*.scn"))[: args.limit]
        used = 0
        for path in files:
            scenario = read_scenario_file(str(path))
            observations = {k: v for k, v in scenario.observations.items() if k in theory.index}
            faulty = [theory.component_index[g] for g in scenario.faults if g in theory.component_index]
            truth = behaviour(circuit, theory, observations, faulty)
            if truth is None or not faulty:
                continue
            used += 1
            for choose in ("entropy", "random"):
                probes, final = probe_run(diagnoser, truth, observations, wires, choose, rng)
                counts[choose].append(probes)
                exact[choose] += final == frozenset(scenario.faults)
        seconds = (time.perf_counter() - started) / max(1, used)
        load = os.getloadavg()[0]
        if not used:
            print(f"{name:8s} no usable scenario")
            continue
        e, r = counts["entropy"], counts["random"]
        print(
            f"{name:8s} {used:4d} {statistics.mean(e):12.2f} {max(e):4d} {statistics.mean(r):11.2f} {max(r):4d}"
            f" {exact['entropy']:>6d}/{exact['random']:<7d} {seconds:10.2f}  {load:.1f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
