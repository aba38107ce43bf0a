"""What the supervisor's loop asks of whoever carries its repair plans out: :class:`Repairer`.

:class:`mbd.repair.executor.RepairExecutor` is the one the supervisor builds (seed
Section 6.5: stop, then start in dependency order, with budgets and a history); the
loop (:mod:`mbd.supervision.loop`) knows it through this protocol only, so every call
it makes is typed and none is probed for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.executor import RepairReport
    from mbd.repair.history import RepairHistory
    from mbd.repair.planner import RepairPlan

__all__ = ["Repairer"]


class Repairer(Protocol):
    """Carries repair plans out, one at a time, and keeps the budgets and the history."""

    #: The history it owns (None: it keeps none).
    history: RepairHistory | None
    #: How an operator ends an escalation (said with every refusal); the loop adds its own way.
    acknowledge_hint: str

    def execute(self, plan: RepairPlan, *, deadline: float | None = None) -> RepairReport:
        """Carry ``plan`` out before ``deadline`` (a time on the repairer's clock; None: its own)."""
        ...

    def resume(self) -> RepairReport | None:
        """Complete the attempt an earlier supervisor left half done; None when there is none."""
        ...

    def managed(self) -> frozenset[str]:
        """The components it may restart, without waiting for the process control (a cached set)."""
        ...

    def escalation_reason(self) -> str:
        """Why repairs are refused now ("" when they are not)."""
        ...

    def acknowledge(self, by: str = "operator", at: float | None = None) -> str:
        """Record the operator's acknowledgement of an escalation; the escalation it ended."""
        ...

    def check_acknowledged(self) -> bool:
        """Take up an acknowledgement another process recorded; True when one was."""
        ...

    def mark_recovered(self, at: float) -> None:
        """The system is healthy again: close the history's episode."""
        ...

    def close(self) -> None:
        """Stop its own threads and wait for them."""
        ...
