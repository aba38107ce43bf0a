"""A gate-level circuit over theory atoms: topological order, cones, bit-parallel simulation.

Built from the gate structure that :func:`mbd.models.gates.encode_gate` records,
so it speaks the theory's atoms and component indices.  Simulation is
bit-parallel: every net value is a Python integer whose bit ``j`` is the value
in lane ``j``, so one pass evaluates many input patterns or many injected
faults at once (the classic parallel-fault simulation of logic testing).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

from mbd.logic.theory import Theory
from mbd.models.gates import GateInfo, gate_structure

__all__ = ["Circuit", "Step", "circuit_of", "compile_circuit"]

_AND, _OR, _XOR, _BUF = 0, 1, 2, 3
_CODES = {
    "and": (_AND, False),
    "nand": (_AND, True),
    "or": (_OR, False),
    "nor": (_OR, True),
    "xor": (_XOR, False),
    "xnor": (_XOR, True),
    "buf": (_BUF, False),
    "not": (_BUF, True),
}


@dataclass(frozen=True)
class Step:
    """One gate in simulation form: its function code, negation, input and output atoms."""

    component: int
    code: int
    negate: bool
    inputs: tuple[int, ...]
    output: int


class Circuit:
    """An acyclic gate network; raises ValueError on a cycle."""

    def __init__(self, gates: Sequence[GateInfo]) -> None:
        self.gates = {g.component: g for g in gates}
        self.driver: dict[int, int] = {g.output: g.component for g in gates}
        readers: dict[int, list[int]] = {}
        for g in gates:
            for atom in g.inputs:
                readers.setdefault(atom, []).append(g.component)
        self.readers = readers
        #: atoms read by some gate and driven by none: the primary inputs.
        self.primary_inputs = tuple(sorted(a for a in readers if a not in self.driver))
        order: list[int] = []
        state: dict[int, int] = {}
        for g in gates:  # iterative DFS topological sort
            if g.component in state:
                continue
            stack: list[tuple[int, int]] = [(g.component, 0)]
            state[g.component] = 1
            while stack:
                comp, pos = stack.pop()
                ins = self.gates[comp].inputs
                if pos < len(ins):
                    stack.append((comp, pos + 1))
                    pred = self.driver.get(ins[pos])
                    if pred is None:
                        continue
                    if state.get(pred) == 1:
                        raise ValueError("the gate network has a cycle")
                    if pred not in state:
                        state[pred] = 1
                        stack.append((pred, 0))
                else:
                    state[comp] = 2
                    order.append(comp)
        self.order = order
        self.steps = [Step(c, *_CODES[self.gates[c].kind], self.gates[c].inputs, self.gates[c].output) for c in order]
        self._fanout_cache: dict[int, frozenset[int]] = {}

    # -- structure -------------------------------------------------------------------------
    def fanin_cone(self, atoms: Iterable[int]) -> set[int]:
        """Components from which some of ``atoms`` can be reached (including their drivers)."""
        seen: set[int] = set()
        stack = [self.driver[a] for a in atoms if a in self.driver]
        while stack:
            comp = stack.pop()
            if comp in seen:
                continue
            seen.add(comp)
            for atom in self.gates[comp].inputs:
                pred = self.driver.get(atom)
                if pred is not None and pred not in seen:
                    stack.append(pred)
        return seen

    # -- simulation ------------------------------------------------------------------------
    def simulate(
        self,
        inputs: Mapping[int, int],
        width: int = 1,
        flips: Mapping[int, int] | None = None,
        forced: Mapping[int, tuple[int, int]] | None = None,
        flip_of: Callable[[int], int] | None = None,
    ) -> dict[int, int]:
        """Bit-parallel simulation over ``width`` lanes.

        ``inputs`` maps primary input atoms to lane words (missing ones are 0).
        ``flips[c]`` is a lane mask in which component ``c``'s output is the
        negation of its function; ``forced[c] = (mask, value)`` sets its output
        to ``value`` in the lanes of ``mask``.  ``flip_of(c)``, if given, computes
        component ``c``'s flip mask on the fly (for lane layouts whose masks are
        too many to hold at once).  Returns atom -> lane word.
        """
        full = (1 << width) - 1
        values: dict[int, int] = {a: inputs.get(a, 0) & full for a in self.primary_inputs}
        flips = flips or {}
        forced = forced or {}
        for step in self.steps:
            ins = step.inputs
            if step.code == _AND:
                v = full
                for a in ins:
                    v &= values[a]
            elif step.code == _OR:
                v = 0
                for a in ins:
                    v |= values[a]
            elif step.code == _XOR:
                v = 0
                for a in ins:
                    v ^= values[a]
            else:
                v = values[ins[0]]
            if step.negate:
                v ^= full
            flip = flips.get(step.component)
            if flip:
                v ^= flip
            if flip_of is not None:
                flip = flip_of(step.component)
                if flip:
                    v ^= flip
            force = forced.get(step.component)
            if force is not None:
                v = (v & ~force[0]) | (force[1] & force[0])
            values[step.output] = v
        return values

    @staticmethod
    def evaluate(steps: Sequence[Step], values: Mapping[int, int], full: int, flipped: int) -> int:
        """The output of the last of ``steps``, recomputed from ``values`` with ``flipped`` inverted.

        ``steps`` are a part of the circuit in topological order (a dominator
        region, root last); their own nets are recomputed over the lanes of
        ``full``, every other net is read from ``values``.
        """
        local: dict[int, int] = {}
        v = 0
        for step in steps:
            ins = [local[a] if a in local else values[a] for a in step.inputs]
            if step.code == _AND:
                v = full
                for x in ins:
                    v &= x
            elif step.code == _OR:
                v = 0
                for x in ins:
                    v |= x
            elif step.code == _XOR:
                v = 0
                for x in ins:
                    v ^= x
            else:
                v = ins[0]
            if step.negate:
                v ^= full
            if step.component == flipped:
                v ^= full
            local[step.output] = v
        return v


def circuit_of(theory: Theory) -> Circuit | None:
    """The circuit of a gates-only theory, or None (mixed theory or a cycle)."""
    gates = gate_structure(theory)
    if gates is None:
        return None
    try:
        return Circuit(gates)
    except ValueError:
        return None


def compile_circuit(model: object) -> Theory:
    """A theory of a gate-level model (``.bench`` or DXC): gates, plus every port as an atom.

    :func:`mbd.compile_model` does the same for gate models; this one
    serves the circuit tools and tests without the rest of the compiler.
    """
    from mbd.models.gates import encode_gate
    from mbd.models.model import Model

    assert isinstance(model, Model)
    theory = Theory(name=model.name)
    for component in model.components.values():
        encode_gate(theory, component)
    for net in (*model.inputs, *model.outputs):
        theory.atom(net)
    return theory
