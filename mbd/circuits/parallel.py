"""Exact single- and double-fault diagnosis by parallel-fault simulation (weak fault model).

Applies to an acyclic gate network whose primary inputs are all observed, so
the all-normal prediction is unique.  Let W be the observed nets whose value
differs from the prediction.

* D = {} is a diagnosis iff W is empty.
* Single faults: {g} is a diagnosis iff flipping g's output reproduces every
  observation (its function's value gives the prediction, which fails).  Only
  gates whose fan-out reaches every net of W can (a wrong net that g cannot
  reach keeps its predicted value); one simulation lane per such gate.
* Double faults, when no single fault exists: {a, b} is a diagnosis iff some
  output value v of a and the inverted function at b reproduce every
  observation (b at its function's value would make {a} a diagnosis alone,
  which there is none).  Every wrong net is reached by a or b, so one of them,
  call it a, lies in the fan-in cone of w*, the wrong net with the smallest
  cone; and b must reach every wrong net that a does not.  One lane per
  (a, v, b) that passes these tests, in as few wide simulations as the lane
  limit allows.

This is the classic parallel-fault simulation of test generation (Seshu 1965;
Abramovici, Breuer and Friedman, "Digital Systems Testing and Testable Design",
ch. 5), used here as an exact diagnosis step.  Python integers are the bit
vectors: one pass over the gates costs a few big-integer operations per gate,
whatever the number of lanes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

from mbd.circuits.netlist import Circuit

__all__ = ["FaultSimulator", "Checks"]

#: The observed driven nets and their values: (atom, value) pairs.
Checks = Sequence[tuple[int, bool]]

_LANE_LIMIT = 1 << 20


@dataclass
class _Context:
    checks: list[tuple[int, bool]]
    inputs: dict[int, int]
    reach: dict[int, int]  # component -> mask over the positions of checks
    wrong: int  # mask over the positions of checks


class FaultSimulator:
    """Single- and double-fault diagnosis of one circuit by bit-parallel simulation."""

    def __init__(self, circuit: Circuit) -> None:
        self.circuit = circuit
        self._reach_cache: dict[tuple[int, ...], dict[int, int]] = {}
        self.simulations = 0
        self.lanes = 0

    def _reach(self, atoms: tuple[int, ...]) -> dict[int, int]:
        cached = self._reach_cache.get(atoms)
        if cached is not None:
            return cached
        position = {atom: i for i, atom in enumerate(atoms)}
        reach: dict[int, int] = {}
        circuit = self.circuit
        for component in reversed(circuit.order):
            out = circuit.gates[component].output
            mask = 1 << position[out] if out in position else 0
            for reader in circuit.readers.get(out, ()):
                mask |= reach[reader]
            reach[component] = mask
        if len(self._reach_cache) < 16:
            self._reach_cache[atoms] = reach
        return reach

    def prepare(self, inputs: Mapping[int, bool], checks: Checks) -> _Context | None:
        """Simulate the prediction; None when every observation matches it."""
        checks = sorted(checks)
        ins = {atom: int(value) for atom, value in inputs.items()}
        self.simulations += 1
        predicted = self.circuit.simulate(ins)
        wrong = 0
        for i, (atom, value) in enumerate(checks):
            if predicted[atom] != int(value):
                wrong |= 1 << i
        if not wrong:
            return None
        reach = self._reach(tuple(atom for atom, _ in checks))
        return _Context(checks, ins, reach, wrong)

    def _run(self, ctx: _Context, width: int, flips: dict[int, int],
             forced: dict[int, tuple[int, int]]) -> int:
        """Lanes (bit mask) in which every observation is reproduced."""
        full = (1 << width) - 1
        words = {atom: (full if v else 0) for atom, v in ctx.inputs.items()}
        self.simulations += 1
        self.lanes += width
        values = self.circuit.simulate(words, width, flips=flips, forced=forced)
        ok = full
        for atom, value in ctx.checks:
            ok &= values[atom] if value else ~values[atom] & full
            if not ok:
                break
        return ok

    def singles(self, ctx: _Context) -> list[int]:
        """Every single-gate diagnosis (components), given that D = {} is not one."""
        wrong = ctx.wrong
        lanes = [c for c, mask in ctx.reach.items() if mask & wrong == wrong]
        if not lanes:
            return []
        ok = self._run(ctx, len(lanes), {c: 1 << i for i, c in enumerate(lanes)}, {})
        return sorted(c for i, c in enumerate(lanes) if ok >> i & 1)

    def pairs(self, ctx: _Context) -> list[frozenset[int]]:
        """Every two-gate diagnosis, given that there is no single-gate one."""
        wrong, reach = ctx.wrong, ctx.reach
        relevant = [c for c, mask in reach.items() if mask]
        bits = [i for i in range(len(ctx.checks)) if wrong >> i & 1]
        star = min(bits, key=lambda i: sum(1 for c in relevant if reach[c] >> i & 1))
        firsts = [c for c in relevant if reach[c] >> star & 1]
        by_need: dict[int, list[int]] = {}
        found: set[frozenset[int]] = set()
        batch: list[tuple[int, int, list[int]]] = []  # (a, v, partners)
        width = 0

        def flush() -> None:
            nonlocal batch, width
            if not batch:
                return
            flips: dict[int, int] = {}
            forced: dict[int, tuple[int, int]] = {}
            lane = 0
            for a, v, partners in batch:
                block = ((1 << len(partners)) - 1) << lane
                mask, value = forced.get(a, (0, 0))
                forced[a] = (mask | block, value | (block if v else 0))
                for b in partners:
                    flips[b] = flips.get(b, 0) | (1 << lane)
                    lane += 1
            ok = self._run(ctx, lane, flips, forced)
            lane = 0
            for a, _v, partners in batch:
                for b in partners:
                    if ok >> lane & 1:
                        found.add(frozenset((a, b)))
                    lane += 1
            batch, width = [], 0

        for a in firsts:
            need = wrong & ~reach[a]
            partners = by_need.get(need)
            if partners is None:
                partners = [c for c in relevant if reach[c] & need == need]
                by_need[need] = partners
            partners = [b for b in partners if b != a]
            if not partners:
                continue
            for v in (0, 1):
                if width + len(partners) > _LANE_LIMIT:
                    flush()
                batch.append((a, v, partners))
                width += len(partners)
        flush()
        return sorted(found, key=sorted)
