"""The gate library (weak fault model): a normal gate computes its function.

Each gate ``g`` with inputs ``i1..ik`` and output ``o`` contributes the clauses of
``not AB(g) implies (o iff f(i1, ..., ik))``.  Any number of inputs.
"""

from __future__ import annotations

from mbd.errors import ModelError
from mbd.logic.theory import Theory
from mbd.models.model import Component

__all__ = ["encode_gate", "evaluate_gate", "GATE_FUNCTIONS"]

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


def encode_gate(theory: Theory, component: Component) -> None:
    """Add the clauses of one gate component to the theory."""
    kind = component.type or ""
    inputs = [theory.atom(net) for net in component.gate_inputs]
    output = theory.atom(component.gate_output)
    ab = theory.ab[theory.add_component(component.name)]
    if kind in ("not", "buf") and len(inputs) != 1:
        raise ModelError(f"gate {component.name!r} of type {kind} needs exactly one input",
                         component.location.source if component.location else None,
                         component.location.line if component.location else None)
    if not inputs:
        raise ModelError(f"gate {component.name!r} has no inputs",
                         component.location.source if component.location else None,
                         component.location.line if component.location else None)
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
            theory.add_clauses([
                (ab, -o, acc, last), (ab, -o, -acc, -last),
                (ab, o, -acc, last), (ab, o, acc, -last),
            ])
    else:
        raise ModelError(f"unknown gate type {kind!r}")
