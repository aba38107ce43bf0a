"""Predicates over measured quantities, grounded with a hysteresis (seed Sections 5.1-5.2).

``inReach(ball)`` is true while the measured distance is below a threshold;
with the predicate hysteresis of Section 5.2 its truth value changes only on a
significant change of the distance (``x < th + h`` to stay true, ``x < th - h``
to become true; ``h`` absolute or relative to ``th``), which is the commitment
to a plan the seed asks for.  Every predicate is false at the start and false
while its quantity is not measured (the closed world of Section 4.2: "any
predicate remains false until it is observed as true").

The hysteresis itself is :class:`mbd.observers.hysteresis.Hysteresis`, the one the
``value`` observers ground hardware predicates with: one implementation for
the supervisor's observations and the planner's beliefs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Mapping

from mbd.observers.hysteresis import Hysteresis

__all__ = ["GroundedPredicate", "Grounding"]


@dataclass
class GroundedPredicate:
    """One ground atom over one measured quantity: ``when`` ``below`` (distance) or ``above``."""

    atom: str
    threshold: float
    size: float = 0.0
    relative: float | None = None
    when: str = "below"
    _hysteresis: Hysteresis = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._hysteresis = Hysteresis(self.threshold, self.size, self.relative, self.when)

    @property
    def value(self) -> bool:
        return self._hysteresis.state

    def update(self, measurement: float | None) -> bool:
        """Take one measurement (None: not measured, the predicate falls back to false)."""
        if measurement is None:
            self._hysteresis.reset()
            return False
        return self._hysteresis.update(measurement)


class Grounding:
    """A set of grounded predicates: measurements in, ``obs(t)`` literals out."""

    def __init__(self, predicates: Iterable[GroundedPredicate]) -> None:
        self.predicates = {p.atom: p for p in predicates}

    def ground(self, measurements: Mapping[str, float | None]) -> dict[str, bool]:
        """Update each predicate from the measurement of its atom (missing: not measured)."""
        return {atom: p.update(measurements.get(atom)) for atom, p in self.predicates.items()}

    def values(self) -> dict[str, bool]:
        return {atom: p.value for atom, p in self.predicates.items()}
