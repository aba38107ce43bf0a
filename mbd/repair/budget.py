"""Restart budgets over a sliding window (Erlang/OTP's supervisor intensity and period).

OTP: "if more than MaxR restarts occur within MaxT seconds, the supervisor
terminates all the child processes and then itself".  Here a
:class:`RestartWindow` remembers when restarts happened, by the clock the
caller passes in, and says whether one more would exceed the budget.
"""

from __future__ import annotations

from collections import deque

from mbd.repair.policy import Budget

__all__ = ["RestartWindow"]


class RestartWindow:
    """The restarts counted against one :class:`Budget`, forgetting those older than its window."""

    def __init__(self, budget: Budget) -> None:
        self.budget = budget
        self._times: deque[float] = deque()

    def _forget(self, now: float) -> None:
        while self._times and self._times[0] <= now - self.budget.within:
            self._times.popleft()

    def count(self, now: float) -> int:
        """Restarts within the window ending at ``now``."""
        self._forget(now)
        return len(self._times)

    def allows(self, now: float) -> bool:
        """Whether one more restart at ``now`` stays within the budget."""
        return self.count(now) < self.budget.restarts

    def charge(self, now: float) -> None:
        """Count one restart at ``now`` (times may come out of order: they are kept sorted)."""
        self._forget(now)
        if self._times and now < self._times[-1]:
            self._times.append(now)
            self._times = deque(sorted(self._times))
        else:
            self._times.append(now)
