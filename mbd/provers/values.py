"""Value propagation for adders and multipliers (the seed's Section 6.1.2).

A normal adder gives ``out = in1 + in2``, ``in2 = out - in1``, ``in1 = out - in2``;
a normal multiplier gives ``out = in1 * in2``, ``in2 = out / in1`` and
``in1 = out / in2`` when the divisor is not 0, and ``in2 = 0`` (``in1 = 0``)
when ``out = 0`` and the other input is not 0.  Values are exact rationals.

Every derived value carries the set of components it rests on (its
environment, as in de Kleer's ATMS); two different values for one port are a
conflict, the union of their environments.  Propagation is sound (every
reported conflict is a real one) and decides consistency whenever each port's
value is determined by local propagation, as in the seed's examples; it does
not solve underdetermined systems of equations.
"""

from __future__ import annotations

from fractions import Fraction

from mbd.logic.theory import Theory, ValueConstraint
from mbd.models.observations import Observations

__all__ = ["ValueProver", "propagate"]

_Env = frozenset[int]


def _rules(c: ValueConstraint) -> list[tuple[str, tuple[str, str], str]]:
    """(operation, (argument ports), target port) for one constraint."""
    if c.kind == "adder":
        return [("add", (c.in1, c.in2), c.out), ("sub", (c.out, c.in1), c.in2), ("sub", (c.out, c.in2), c.in1)]
    return [
        ("mul", (c.in1, c.in2), c.out),
        ("div", (c.out, c.in1), c.in2),
        ("div", (c.out, c.in2), c.in1),
    ]


def _apply(op: str, x: Fraction, y: Fraction) -> Fraction | None:
    if op == "add":
        return x + y
    if op == "sub":
        return x - y
    if op == "mul":
        return x * y
    # div: out / in; out = 0 and in != 0 gives 0, which this also covers
    if y == 0:
        return None
    return x / y


def propagate(
    constraints: list[ValueConstraint], normals: frozenset[int] | None, observed: dict[str, Fraction]
) -> _Env | None:
    """Propagate values through the normal constraints; a conflict or None."""
    values: dict[str, tuple[Fraction, _Env]] = {p: (v, frozenset()) for p, v in observed.items()}
    active = [c for c in constraints if normals is None or c.component in normals]
    watch: dict[str, list[tuple[ValueConstraint, str, tuple[str, str], str]]] = {}
    for c in active:
        for op, args, target in _rules(c):
            for port in args:
                watch.setdefault(port, []).append((c, op, args, target))
    agenda = list(values)
    while agenda:
        port = agenda.pop()
        for c, op, (a, b), target in watch.get(port, ()):
            if a not in values or b not in values:
                continue
            (va, ea), (vb, eb) = values[a], values[b]
            result = _apply(op, va, vb)
            if result is None:
                continue
            env = ea | eb | {c.component}
            known = values.get(target)
            if known is None:
                values[target] = (result, env)
                agenda.append(target)
            elif known[0] != result:
                return known[1] | env
    return None


class ValueProver:
    """Consistency of value components by propagation (see the module docstring)."""

    name = "values"

    def __init__(self, theory: Theory) -> None:
        self.theory = theory
        self.constraints = list(theory.values)
        self.all_components = frozenset(range(len(theory.components)))
        self.observed: dict[str, Fraction] = {}
        self.checks = 0
        self._cache: dict[frozenset[int], _Env | None] = {}

    def reset(self, observations: Observations) -> None:
        ports = self.theory.value_ports
        self.observed = {
            name: Fraction(value)
            for name, value in observations.items()
            if name in ports and not isinstance(value, bool)
        }
        self._cache = {}

    def conflict(self, excluded: frozenset[int]) -> frozenset[int] | None:
        return self.conflict_of(self.all_components - excluded)

    def consistent_with_faults(self, excluded: frozenset[int]) -> bool:
        # an abnormal value component constrains nothing
        return self.conflict(excluded) is None

    def conflict_of(self, normals: frozenset[int]) -> frozenset[int] | None:
        self.checks += 1
        if normals in self._cache:
            return self._cache[normals]
        found = propagate(self.constraints, normals, self.observed)
        self._cache[normals] = found
        return found
