"""How a repair can end: :class:`Outcome`, shared by the executor's reports and the history.

The values are the ``outcome`` fields written to the repair history
(:mod:`mbd.repair.history`) and to the supervisor's ``repair`` events
(:mod:`mbd.events`), so files written before these names existed read
the same.  An :class:`Outcome` is a ``str``: it compares equal to its value and is
written as its value in JSON.
"""

from __future__ import annotations

import enum

__all__ = ["Outcome", "RECORDED_OUTCOMES"]


class Outcome(str, enum.Enum):
    """The end of one repair attempt (seed Section 6.5 and the executor's budgets)."""

    #: Every component of the restart set is up, every action done.
    REPAIRED = "repaired"
    #: A component did not come up, or an action failed.
    FAILED = "failed"
    #: The repair's deadline passed.
    TIMEOUT = "timeout"
    #: The process control raised.
    ERROR = "error"
    #: A restart budget was spent: the safe actions were taken, the component given up on.
    ESCALATED = "escalated"
    #: An interrupted repair finished by a later executor.
    COMPLETED = "completed"
    #: Nothing done: the components were given up on, or there was nothing to do (never recorded).
    REFUSED = "refused"

    def __str__(self) -> str:
        return self.value


#: The outcomes a history records (a refused plan is not an attempt).
RECORDED_OUTCOMES = frozenset(Outcome) - {Outcome.REFUSED}
