"""Carrying out a repair plan: ordered stop and start, readiness, budgets, escalation, history.

The seed's repair module (Section 6.5) "first stops the malfunctioning modules
and all modules which are strongly coupled to stopped modules.  After that it
restarts all stopped modules according to their modeled dependencies."  The
:class:`RepairExecutor` does that through a
:class:`~mbd.repair.process_control.ProcessControl`, and adds what trusted
supervisors have (Erlang/OTP, systemd):

- it waits until each started component is really up (its readiness rule)
  before starting the next, with a timeout;
- a start that does not become ready is retried, as long as the component's
  restart budget allows;
- restart budgets over a sliding window of the clock passed in
  (:mod:`mbd.repair.budget`); a repair or retry that would go over one is not
  made: the executor *escalates* instead, exactly once, by taking the
  policy's safe actions and reporting the components as failed, and refuses
  further repairs until :meth:`RepairExecutor.reset`;
- every attempt is recorded in the :class:`~mbd.repair.history.RepairHistory`;
- every step is a :class:`RepairEvent` passed to ``on_event`` (the
  supervisor's log, live view and report are built from these).

Event kinds, in the order they can happen: ``repair`` (a plan is taken up;
detail lists the set), ``unmanaged`` (a component of the set the process
control does not run, such as a hardware component: left alone), ``stop`` / ``stopped`` (detail: ``terminated`` or
``killed after T s``), ``start`` / ``ready`` / ``not-ready``, ``retry``, ``skipped`` (not started because
an earlier component of the order did not come up),
``budget-spent`` (detail names the budget), ``escalate``, ``safe-stop`` /
``safe-stopped``, ``failed`` (a component reported failed), ``repaired`` or
``repair-failed`` (end of the plan), ``refused`` (escalated earlier).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from mbd.repair.budget import RestartWindow
from mbd.repair.history import RepairHistory
from mbd.repair.planner import RepairPlan
from mbd.repair.policy import Budget, RepairPolicy
from mbd.repair.process_control import ProcessControl

__all__ = ["RepairEvent", "RepairReport", "RepairExecutor", "DEFAULT_READY_TIMEOUT"]

#: Ready timeout for a component when neither the policy nor its launch description gives one.
DEFAULT_READY_TIMEOUT = 10.0


@dataclass(frozen=True)
class RepairEvent:
    """One step of a repair: what (``kind``), to which ``component`` (None: the repair), when (``at``)."""

    kind: str
    component: str | None
    at: float
    detail: str = ""


@dataclass
class RepairReport:
    """What a repair did.

    ``outcome`` is ``repaired`` (every component of the set is up),
    ``failed`` (one did not come up and no budget was spent: its start was
    not retried), ``escalated`` (a budget was spent and the safe action
    taken) or ``refused`` (the executor had escalated before).
    """

    restart_set: tuple[str, ...]
    outcome: str
    started_at: float
    done_at: float
    stopped: list[str] = field(default_factory=list)
    started: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    events: list[RepairEvent] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        """The repair as the demo report writes it (docs/contracts.md section 5)."""
        return {
            "at": self.started_at,
            "stopped": list(self.stopped),
            "started": list(self.started),
            "done_at": self.done_at,
            "outcome": self.outcome,
            "failed": list(self.failed),
        }


class _Escalation(Exception):
    def __init__(self, budget: Budget, component: str | None) -> None:
        super().__init__()
        self.budget = budget
        self.component = component


class RepairExecutor:
    """Carry out repair plans on a :class:`ProcessControl` under a :class:`RepairPolicy`.

    ``clock`` is a monotonic clock (seconds); budgets and event times use it,
    so tests drive the budgets with a fake clock.  ``history`` (optional)
    records every attempt; when its current episode ends with an escalation,
    the executor starts escalated (a restarted supervisor does not undo the
    safe action), until :meth:`reset` or the history's ``mark_recovered``.  The
    repairs it shows within the budgets' windows count against the budgets
    (one restart per repair: retries are not recorded), when they were stamped
    by the same clock.
    ``on_event`` receives every :class:`RepairEvent`
    as it happens; an ``on_event`` that raises is not the repair's problem:
    the error is kept in :attr:`event_errors` and the repair goes on.
    """

    def __init__(
        self,
        control: ProcessControl,
        policy: RepairPolicy | None = None,
        history: RepairHistory | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_event: Callable[[RepairEvent], None] | None = None,
    ) -> None:
        self.control = control
        self.policy = policy if policy is not None else RepairPolicy()
        self.history = history
        self.clock = clock
        self.on_event = on_event
        self.event_errors: list[BaseException] = []
        self._stack = RestartWindow(self.policy.stack_budget) if self.policy.stack_budget else None
        self._windows = {name: RestartWindow(b) for name, b in self.policy.budgets.items()}
        self.escalated = False
        self.failed: list[str] = []
        if history is not None:  # an escalation outlives a supervisor restart
            attempts = history.attempts()
            if attempts and attempts[-1].outcome == "escalated":
                self.escalated = True
                self.failed = [n for n in attempts[-1].detail.split(", ") if n]
            self._charge_from_history(history)

    def _charge_from_history(self, history: RepairHistory) -> None:
        """Count the repairs the history shows within the budgets' windows (a crash-looping
        supervisor must not get fresh budgets).  An entry counts only when its clock and wall
        times agree with ours, i.e. it was stamped by the same monotonic clock (same boot)."""
        now, wall = self.clock(), time.time()
        for entry in history.entries:
            if entry.kind != "attempt" or entry.wall is None:
                continue
            age = now - entry.at
            if age < -1.0 or abs((wall - entry.wall) - age) > 2.0:
                continue  # another clock (a reboot, or a fake clock): cannot place it in time
            if self._stack is not None:
                self._stack.charge(entry.at)
            for name in entry.restart_set:
                if name in self._windows:
                    self._windows[name].charge(entry.at)

    # -- public --------------------------------------------------------------

    def execute(self, plan: RepairPlan) -> RepairReport:
        """Stop ``plan.stop_order``, start ``plan.start_order`` waiting for each; report what happened."""
        report = RepairReport(tuple(plan.chosen), "repaired", self.clock(), self.clock())
        wall = time.time()
        if self.escalated:
            self._emit(report, "refused", None, "escalated earlier: " + ", ".join(self.failed))
            report.outcome = "refused"
            report.done_at = self.clock()
            return report
        self._emit(report, "repair", None, " ".join(plan.chosen))
        managed = set(self.control.components())
        for name in plan.start_order:
            if name not in managed:  # e.g. a hardware component of a Chapter 7 model
                self._emit(report, "unmanaged", name, "no process to restart: the process control does not run it")
        try:
            self._charge_repair(plan)
            for name in plan.stop_order:
                if name in managed:
                    self._stop(report, name)
            for name in plan.start_order:
                if name not in managed:
                    continue
                if report.outcome == "failed":
                    self._emit(report, "skipped", name, "not started: " + ", ".join(report.failed) + " did not come up")
                    continue
                self._start_until_ready(report, name, plan)
        except _Escalation as spent:
            self._escalate(report, plan, spent)
        if report.outcome == "repaired":
            self._emit(report, "repaired", None, " ".join(plan.chosen))
        elif report.outcome == "failed":
            self._emit(report, "repair-failed", None, ", ".join(report.failed))
        report.done_at = self.clock()
        if self.history is not None:  # a refused repair did nothing and is not an attempt
            self.history.record(plan.chosen, report.started_at, report.outcome, ", ".join(report.failed), wall)
        return report

    def reset(self) -> None:
        """Leave the escalated state (an operator acknowledged it); budgets start afresh."""
        self.escalated = False
        self.failed = []
        self._stack = RestartWindow(self.policy.stack_budget) if self.policy.stack_budget else None
        self._windows = {name: RestartWindow(b) for name, b in self.policy.budgets.items()}

    # -- steps ---------------------------------------------------------------

    def _emit(self, report: RepairReport, kind: str, component: str | None, detail: str = "") -> None:
        event = RepairEvent(kind, component, self.clock(), detail)
        report.events.append(event)
        if self.on_event is not None:
            try:
                self.on_event(event)
            except Exception as error:  # the log's problem, not the repair's
                self.event_errors.append(error)

    def _charge_repair(self, plan: RepairPlan) -> None:
        now = self.clock()
        if self._stack is not None and not self._stack.allows(now):
            raise _Escalation(self._stack.budget, None)
        for name in plan.chosen:
            window = self._windows.get(name)
            if window is not None and not window.allows(now):
                raise _Escalation(window.budget, name)
        if self._stack is not None:
            self._stack.charge(now)
        for name in plan.chosen:
            if name in self._windows:
                self._windows[name].charge(now)

    def _charge_retry(self, name: str) -> bool:
        """Count a retry of ``name``; False when the component has no budget (no retries then)."""
        window = self._windows.get(name)
        if window is None:
            return False
        now = self.clock()
        if not window.allows(now):
            raise _Escalation(window.budget, name)
        window.charge(now)
        return True

    def _stop(self, report: RepairReport, name: str, kind: str = "stop", record: bool = True) -> None:
        self._emit(report, kind, name)
        status = self.control.stop(name, self.policy.stop_timeout(name))
        self._emit(report, kind + "ped", name, status.detail)
        if kind == "stop" and record and name not in report.stopped:
            report.stopped.append(name)

    def _ready_timeout(self, name: str) -> float:
        spec = getattr(self.control, "spec", None)
        default = DEFAULT_READY_TIMEOUT
        if callable(spec):
            try:
                default = float(spec(name).ready_timeout)
            except Exception:
                default = DEFAULT_READY_TIMEOUT
        return self.policy.ready_timeout(name, default)

    def _start_until_ready(self, report: RepairReport, name: str, plan: RepairPlan) -> None:
        timeout = self._ready_timeout(name)
        while True:
            self._emit(report, "start", name)
            status = self.control.start(name)
            if status.state == "failed":
                self._emit(report, "not-ready", name, status.detail)
                ready = False
            else:
                ready = self.control.wait_ready(name, timeout)
                if ready:
                    self._emit(report, "ready", name)
                else:
                    now_status = self.control.status(name)
                    self._emit(report, "not-ready", name, now_status.detail or f"not ready within {timeout:g} s")
            if ready:
                if name not in report.started:
                    report.started.append(name)
                return
            if not self._charge_retry(name):
                report.outcome = "failed"
                report.failed.append(name)
                self._emit(report, "failed", name, "did not become ready; no restart budget to retry it")
                return
            self._emit(report, "retry", name)
            self._stop(report, name, record=False)

    def _escalate(self, report: RepairReport, plan: RepairPlan, spent: _Escalation) -> None:
        budget = spent.budget
        what = f"component {spent.component}" if spent.component else "the stack"
        self._emit(
            report,
            "budget-spent",
            spent.component,
            f"restart budget of {what} spent: {budget.restarts} restarts within {budget.within:g} s",
        )
        self.escalated = True
        report.outcome = "escalated"
        self._emit(report, "escalate", spent.component, ", ".join(a.kind for a in self.policy.safe_actions) or "report")
        for action in self.policy.safe_actions:
            names: Sequence[str] = action.components if action.kind == "stop" else plan.stop_order
            for name in names:
                if name in self.control.components():
                    self._stop(report, name, "safe-stop")
        failed = [spent.component] if spent.component else list(plan.chosen)
        for name in failed:
            if name not in self.failed:
                self.failed.append(name)
            report.failed.append(name)
            mark = getattr(self.control, "mark_failed", None)
            if callable(mark):
                mark(name, f"restart budget spent ({budget.restarts} within {budget.within:g} s)")
            self._emit(report, "failed", name, f"restart budget of {what} spent")
