"""The gate library (weak fault model): a normal gate computes its function.

Each gate ``g`` with inputs ``i1..ik`` and output ``o`` contributes the clauses of
``not AB(g) implies (o iff f(i1, ..., ik))``.  Any number of inputs.

Wide gates are encoded in linear size: an AND/OR/NAND/NOR of k inputs is the
k + 1 clauses of its Tseitin definition guarded by ``AB(g)`` (no auxiliary
atoms); an XOR/XNOR of k inputs is a chain of k - 2 unguarded two-input XOR
definitions through fresh atoms and one guarded two-input XOR at the end (4
clauses per link, where the flat CNF would need 2^(k-1) clauses).

:func:`encode_gate` also records the gate's structure (kind, input and output
atoms) on the theory; :func:`gate_structure` returns it.  Circuit engines
(:mod:`mbd.search.maxsat`) use it for simulation and cone-of-influence
reductions; a theory that holds clauses other than gates' gets no structure
(:func:`gate_structure` returns None) and is handled by SAT alone.
"""

from __future__ import annotations

from dataclasses import dataclass

from mbd.errors import ModelError
from mbd.logic.theory import Theory
from mbd.models.model import Component

__all__ = ["encode_gate", "evaluate_gate", "gate_structure", "GateInfo", "GATE_FUNCTIONS"]

GATE_FUNCTIONS = ("and", "or", "nand", "nor", "xor", "xnor", "not", "buf")


def evaluate_gate(kind: str, values: list[bool]) -> bool:
    """The output of a normal gate of this kind on these input values."""
    if kind in ("and", "nand"):
        out = all(values)
    elif kind in ("or", "nor"):
        out = any(values)
    elif kind in ("xor", "xnor"):
        out = sum(values) % 2 == 1
    elif kind in ("not", "buf"):
        out = values[0]
    else:
        raise ValueError(kind)
    return (not out) if kind in ("nand", "nor", "xnor", "not") else out


@dataclass(frozen=True)
class GateInfo:
    """A gate as the theory sees it: component index, kind, input atoms, output atom."""

    component: int
    kind: str
    inputs: tuple[int, ...]
    output: int


def gate_structure(theory: Theory) -> list[GateInfo] | None:
    """The gates :func:`encode_gate` added, if the theory consists of gates only.

    None when some component or clause did not come from :func:`encode_gate`
    (a mixed theory), so that callers fall back to reasoning on clauses.
    """
    record = theory.gate_record
    if record is None:
        return None
    gates, clause_count = record
    if clause_count != len(theory.clauses) or len(gates) != len(theory.components):
        return None
    return list(gates.values())


def encode_gate(theory: Theory, component: Component) -> None:
    """Add the clauses of one gate component to the theory."""
    before = len(theory.clauses)
    _encode(theory, component)
    gates, clause_count = theory.gate_record or ({}, 0)
    index = theory.component_index[component.name]
    if clause_count == before and index not in gates:
        gates[index] = GateInfo(
            index,
            component.type or "",
            tuple(theory.index[n] for n in component.gate_inputs),
            theory.index[component.gate_output],
        )
        theory.gate_record = (gates, len(theory.clauses))
    else:  # something else added clauses in between: structure no longer describes the theory
        theory.gate_record = ({}, -1)


def _encode(theory: Theory, component: Component) -> None:
    kind = component.type or ""
    inputs = [theory.atom(net) for net in component.gate_inputs]
    output = theory.atom(component.gate_output)
    ab = theory.ab[theory.add_component(component.name)]
    if kind in ("not", "buf") and len(inputs) != 1:
        raise ModelError(
            f"gate {component.name!r} of type {kind} needs exactly one input",
            component.location.source if component.location else None,
            component.location.line if component.location else None,
        )
    if not inputs:
        raise ModelError(
            f"gate {component.name!r} has no inputs",
            component.location.source if component.location else None,
            component.location.line if component.location else None,
        )
    negated = kind in ("nand", "nor", "xnor", "not")
    o = -output if negated else output
    if kind in ("and", "nand"):
        for i in inputs:
            theory.add_clause((ab, -o, i))
        theory.add_clause((ab, o, *(-i for i in inputs)))
    elif kind in ("or", "nor"):
        for i in inputs:
            theory.add_clause((ab, o, -i))
        theory.add_clause((ab, -o, *inputs))
    elif kind in ("not", "buf"):
        theory.add_clause((ab, -o, inputs[0]))
        theory.add_clause((ab, o, -inputs[0]))
    elif kind in ("xor", "xnor"):
        # chain of two-input xors through auxiliary atoms
        acc = inputs[0]
        for nxt in inputs[1:-1]:
            t = theory.fresh("_x")
            theory.add_clauses([(-t, acc, nxt), (-t, -acc, -nxt), (t, -acc, nxt), (t, acc, -nxt)])
            acc = t
        if len(inputs) == 1:
            theory.add_clause((ab, -o, acc))
            theory.add_clause((ab, o, -acc))
        else:
            last = inputs[-1]
            theory.add_clauses(
                [
                    (ab, -o, acc, last),
                    (ab, -o, -acc, -last),
                    (ab, o, -acc, last),
                    (ab, o, acc, -last),
                ]
            )
    else:
        raise ModelError(
            f"unknown gate type {kind!r} of gate {component.name!r}",
            component.location.source if component.location else None,
            component.location.line if component.location else None,
        )
