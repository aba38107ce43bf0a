"""The stable window: when a picture of observations is ready to be diagnosed.

The seed (Section 6.5) waits a fixed five seconds without a change, "because
observers need time to see a fault".  The supervisor knows how long each
observer takes (:meth:`~mbd.supervision.source.ObservationSource.settle_times`:
period, debounce, tick), so the adaptive window waits exactly as long as the
slowest observer that could still change needs: an atom that is true or unknown
can still turn false as a fault spreads, an atom already false cannot spread
further.  ``fixed`` keeps the seed's behaviour.

A fault whose picture keeps changing (the robot carried away while its patrol
commands and stops) never leaves a whole picture unchanged for a window, but its
inconsistency persists: :meth:`StableWindow.settled` gives the observations that
have themselves not changed for their own settle time, and the supervisor
diagnoses on those once they alone contradict the model.
"""

from __future__ import annotations

from typing import Mapping

__all__ = ["StableWindow", "DEFAULT_SETTLE"]

#: Settle time of an atom whose observers the source gives no timing for.
DEFAULT_SETTLE = 1.0


class StableWindow:
    """``fixed`` seconds (the seed), or ``None`` for the adaptive window over ``settle_times``."""

    def __init__(
        self,
        fixed: float | None = None,
        settle_times: Mapping[str, float] | None = None,
        default: float = DEFAULT_SETTLE,
    ) -> None:
        if fixed is not None and fixed < 0:
            raise ValueError("a stable window must not be negative")
        self.fixed = fixed
        self.settle_times = dict(settle_times or {})
        self.default = default
        self._longest = max(self.settle_times.values(), default=default)

    @property
    def adaptive(self) -> bool:
        return self.fixed is None

    def settle(self, atom: str) -> float:
        """How long ``atom``'s observers take at most to report a change."""
        return self.settle_times.get(atom, self.default)

    def longest(self) -> float:
        """The slowest observer's settle time (the window when anything could change)."""
        return self.fixed if self.fixed is not None else self._longest

    def window(self, picture: Mapping[str, bool | None]) -> float:
        """Seconds ``picture`` must stay unchanged before it is diagnosed."""
        if self.fixed is not None:
            return self.fixed
        could_change = [self.settle(a) for a, v in picture.items() if v is not False]
        return max(could_change, default=self.default)

    def settled(self, picture: Mapping[str, bool], changed_at: Mapping[str, float], now: float) -> dict[str, bool]:
        """The observations of ``picture`` that have not changed for their own settle time."""
        out: dict[str, bool] = {}
        for atom, value in picture.items():
            if now - changed_at.get(atom, float("-inf")) >= self.settle(atom):
                out[atom] = value
        return out
