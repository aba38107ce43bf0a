"""Predicate hysteresis: grounding a threshold predicate without flapping.

The seed's Chapter 5 (Section 5.2, after Steinbauer, Weber and Wotawa 2005 and
[FSW04a]): a predicate grounded on a quantity ``x`` with a threshold ``th``
changes its truth value only on a significant change of ``x``.  For a distance
predicate (true below the threshold), with ``l`` the current truth value::

    COND(x, l) = x < th + h   if l
                 x < th - h   otherwise

with an absolute hysteresis size ``h``, or ``th * (1 + h_rel)`` and
``th * (1 - h_rel)`` with a relative size ``h_rel``.  A predicate that is true
above the threshold mirrors this.  As in the seed, a predicate starts false.
Section 5.3 (Table 5.1) shows the effect on a noisy static series: no hysteresis
flips most, a size of half the series' range not at all.
"""

from __future__ import annotations

from typing import Iterable

__all__ = ["Hysteresis", "count_changes"]


class Hysteresis:
    """A threshold predicate with hysteresis (seed Section 5.2).

    ``when`` is ``"below"`` (true when ``x < th``, the seed's distance
    predicates) or ``"above"`` (true when ``x > th``).  Give ``size`` (absolute,
    in ``x``'s units) or ``relative`` (a fraction of ``|th|``), not both.
    """

    __slots__ = ("threshold", "when", "size", "state", "_low", "_high")

    def __init__(
        self,
        threshold: float,
        size: float = 0.0,
        relative: float | None = None,
        when: str = "below",
        initial: bool = False,
    ) -> None:
        if when not in ("below", "above"):
            raise ValueError(f"when={when!r} is not 'below' or 'above'")
        if relative is not None:
            if size:
                raise ValueError("give an absolute or a relative hysteresis size, not both")
            size = abs(threshold) * relative
        if size < 0:
            raise ValueError(f"hysteresis size {size!r} is negative")
        self.threshold = threshold
        self.when = when
        self.size = size
        self.state = initial
        self._low = threshold - size
        self._high = threshold + size

    def reset(self, state: bool = False) -> None:
        """Forget the history: the predicate is ``state`` (false, as at the start)."""
        self.state = state

    def update(self, x: float) -> bool:
        """Take one measurement and return the predicate's truth value."""
        if self.when == "below":
            self.state = x < (self._high if self.state else self._low)
        else:
            self.state = x > (self._low if self.state else self._high)
        return self.state


def count_changes(
    series: Iterable[float],
    threshold: float,
    size: float = 0.0,
    relative: float | None = None,
    when: str = "below",
) -> int:
    """How often the predicate's truth value changes over ``series`` (Table 5.1's n).

    Counted from the initial false, as the seed counts (its Table 5.2 notes that
    a predicate that is always true still changes once).
    """
    predicate = Hysteresis(threshold, size, relative, when)
    changes = 0
    previous = predicate.state
    for x in series:
        current = predicate.update(x)
        if current != previous:
            changes += 1
            previous = current
    return changes
