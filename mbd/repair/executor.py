"""Carrying out a repair plan: ordered stop and start, readiness, budgets, escalation, history.

The seed's repair module (Section 6.5) "first stops the malfunctioning modules
and all modules which are strongly coupled to stopped modules.  After that it
restarts all stopped modules according to their modeled dependencies."  The
:class:`RepairExecutor` does that through a
:class:`~mbd.repair.process_control.ProcessControl`, carries out the hardware
actions of the plan (Section 7.2: a hung encoder is reset) through an
:class:`~mbd.repair.process_control.ActionControl`, and adds what trusted
supervisors have (Erlang/OTP, systemd):

- it waits until each started component is really up (its readiness rule)
  before starting the next, with a timeout; a start that does not become
  ready is retried while the component's restart budget allows;
- restart budgets over a sliding window of the clock passed in
  (:mod:`mbd.repair.budget`); a repair or retry that would go over one is not
  made: the executor *escalates* instead, exactly once per component, by
  taking the policy's safe actions and giving the component up (marked
  failed; it is no longer :meth:`~RepairExecutor.managed`, so the planner
  reports it as a finding instead of planning its restart again), while the
  rest of the system is still repaired;
- it is the only owner of the :class:`~mbd.repair.history.RepairHistory`: an
  attempt is recorded *before* its first stop, and its end when it ends, so a
  supervisor killed half-way leaves an interrupted attempt that
  :meth:`~RepairExecutor.resume` of the next executor completes (it starts what
  is not running, never stops anything, never repeats a finished repair);
- a repair has a deadline of its own: every control call runs on a worker
  thread and is waited for only until the deadline, so a hung call ends the
  repair with outcome ``timeout``; an exception from the control ends it with
  ``error``; either way every component the repair stopped is started again
  (within :attr:`~RepairExecutor.recovery_timeout`), and the attempt is recorded;
- budgets belong to one stack's life: the history read for the stack in force
  (:attr:`~mbd.repair.history.RepairHistory.stack`) shows only its attempts, so a
  new stack starts with fresh budgets while a supervisor restarted on the same stack
  stays escalated; an escalation lasts until the operator acknowledges it
  (:meth:`~RepairExecutor.acknowledge`, ``mbd history reset``, also noticed when
  another process writes it: :meth:`~RepairExecutor.check_acknowledged`); while it
  lasts, each plan it refuses is told as a
  :class:`~mbd.events.RepairRefused` with the reason;
- what happens is told as :mod:`mbd.events` events to ``on_event``:
  :class:`~mbd.events.RepairStarted`,
  :class:`~mbd.events.Action`,
  :class:`~mbd.events.Escalation` and
  :class:`~mbd.events.Repair`; the finer steps are kept in the
  report (:attr:`RepairReport.steps`).
"""

from __future__ import annotations

import enum
import os
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence, TypeVar

from mbd.errors import StackUnavailableError
from mbd.events import Acknowledged, Action, Escalation, Event, Repair, RepairRefused, RepairStarted
from mbd.repair.budget import RestartWindow
from mbd.repair.history import HistoryEntry, RepairHistory
from mbd.repair.outcome import Outcome
from mbd.repair.planner import RepairAction, RepairPlan, RestartSet
from mbd.repair.policy import DEFAULT_POLICY, Budget, RepairPolicy
from mbd.repair.process_control import ActionControl, BatchStop, ProcessControl, ProcessState

__all__ = [
    "DEFAULT_READY_TIMEOUT",
    "MANAGED_REFRESH",
    "RepairExecutor",
    "RepairReport",
    "RepairStep",
    "StepKind",
]

#: Ready timeout for a component when neither the policy nor the control gives one.
DEFAULT_READY_TIMEOUT = 10.0
#: Stop timeout assumed for the default deadline when the policy gives none.
_STOP_GUESS = 10.0
#: Seconds between two refreshes of the managed components (:meth:`RepairExecutor.refresh_managed`).
MANAGED_REFRESH = 2.0
#: Seconds :meth:`RepairExecutor.close` waits for each of the executor's threads.
JOIN_TIMEOUT = 5.0

T = TypeVar("T")


class StepKind(str, enum.Enum):
    """What one step of a repair was (:attr:`RepairReport.steps`)."""

    STOP = "stop"
    STOPPED = "stopped"
    START = "start"
    READY = "ready"
    NOT_READY = "not-ready"
    RETRY = "retry"
    SKIPPED = "skipped"
    ACTION = "action"
    BUDGET_SPENT = "budget-spent"
    SAFE_STOP = "safe-stop"
    SAFE_STOPPED = "safe-stopped"
    FAILED = "failed"
    TIMEOUT = "timeout"
    ERROR = "error"
    RECOVER = "recover"
    REFUSED = "refused"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class RepairStep:
    """One step of a repair, kept in its report: its ``kind``, to which ``component`` (None: the
    repair), when (``at``, the executor's clock)."""

    kind: StepKind
    component: str | None
    at: float
    detail: str = ""


@dataclass
class RepairReport:
    """What a repair did: its :class:`~mbd.repair.outcome.Outcome` (``refused``: nothing done,
    the components were given up on, or nothing to do; ``completed``: an interrupted repair
    finished by :meth:`RepairExecutor.resume`), what it stopped and started, its steps.
    Times are the executor's clock.
    """

    restart_set: tuple[str, ...]
    outcome: Outcome
    started_at: float
    done_at: float
    stopped: list[str] = field(default_factory=list)
    started: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    steps: list[RepairStep] = field(default_factory=list)
    attempt: str = ""
    detail: str = ""
    actions: list[tuple[str, str, str]] = field(default_factory=list)  # (component, action, outcome)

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


class _Timeout(Exception):
    pass


class _ControlError(Exception):
    def __init__(self, what: str, error: BaseException) -> None:
        super().__init__(f"{what}: {type(error).__name__}: {error}")
        self.error = error


class RepairExecutor:
    """Carry out repair plans on a :class:`ProcessControl` under a :class:`RepairPolicy`.

    ``policy`` None is :data:`~mbd.repair.policy.DEFAULT_POLICY` (a restart
    budget for every component); ``RepairPolicy()`` has no budgets at all.
    ``clock`` is a monotonic clock (seconds): budgets, deadlines and the
    report's times use it, so tests drive them with a fake clock; ``wall`` gives
    the events' Unix times.  ``history`` (optional) is owned by the executor
    from now on: it records every attempt, and what it shows counts (an
    escalation or the restarts within a budget's window survive a supervisor
    restart, when stamped by the same clock).  ``actions`` carries out hardware
    actions (default: the control, when it is an
    :class:`~mbd.repair.process_control.ActionControl`).  ``on_event`` receives
    every event as it happens; one that raises is not the repair's problem: the
    error is kept in :attr:`event_errors` (the newest 100).
    """

    def __init__(
        self,
        control: ProcessControl,
        policy: RepairPolicy | None = None,
        history: RepairHistory | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_event: Callable[[Event], None] | None = None,
        *,
        actions: ActionControl | None = None,
        wall: Callable[[], float] = time.time,
        recovery_timeout: float = 30.0,
        poll: float = 0.01,
    ) -> None:
        self.control = control
        self.policy = policy if policy is not None else DEFAULT_POLICY
        self.history = history
        self.clock = clock
        self.wall = wall
        self.on_event = on_event
        self.actions = actions if actions is not None else (control if isinstance(control, ActionControl) else None)
        self.recovery_timeout = recovery_timeout
        self.poll = poll
        self.event_errors: deque[BaseException] = deque(maxlen=100)
        self.escalated = False  # the stack's budget was spent: every repair is refused
        self.failed: list[str] = []  # components given up on (their budget was spent)
        self.held: list[str] = []  # components a safe action stopped: left stopped until reset()
        #: Why repairs are refused: the stack's budget (None: not spent) and each component's,
        #: as (what was spent, since when in Unix seconds).
        self.stack_spent: tuple[str, float] | None = None
        self.spent: dict[str, tuple[str, float]] = {}
        #: How an operator ends an escalation (said with every refusal).
        self.acknowledge_hint = (
            f"mbd history reset --history {history.path}"
            if history is not None and history.path is not None
            else "RepairExecutor.acknowledge()"
        )
        self._stack: RestartWindow | None = None
        self._windows: dict[str, RestartWindow] = {}
        self._lock = threading.Lock()  # one repair at a time
        #: The components the control runs, as last asked (None: not yet); :meth:`managed` reads it.
        self._components: frozenset[str] | None = None
        self._components_problem = ""
        self._refresher: threading.Thread | None = None
        self._closing = threading.Event()
        #: The threads of control calls still running (a hung one outlives its repair): joined on close.
        self._calls: set[threading.Thread] = set()
        self._calls_lock = threading.Lock()
        self._acknowledged = 0
        self._fresh_budgets()
        if history is not None:
            self._acknowledged = len(history.acknowledgements())
            self._restore(history)

    # -- state from the history ----------------------------------------------

    def _fresh_budgets(self) -> None:
        self._stack = RestartWindow(self.policy.stack_budget) if self.policy.stack_budget else None
        self._windows = {}

    def _window(self, name: str) -> RestartWindow | None:
        window = self._windows.get(name)
        if window is None:
            budget = self.policy.budget(name)
            if budget is None:
                return None
            window = self._windows[name] = RestartWindow(budget)
        return window

    def _restore(self, history: RepairHistory) -> None:
        """An escalation outlives a supervisor restart, and so do the restarts within the budgets'
        windows (a crash-looping supervisor must not get fresh budgets).  Only the entries of the
        stack in force since its last acknowledgement count.  An entry counts only when
        its clock and wall times agree with ours, i.e. it was stamped by the same monotonic clock."""
        entries = history.since_acknowledged()
        for entry in entries:
            if entry.kind == "attempt" and entry.outcome == Outcome.ESCALATED:
                names = list(entry.failed) or [n for n in entry.detail.split(", ") if n]
                since = entry.wall if entry.wall is not None else self.wall()
                if "of the stack" in entry.detail:
                    self.escalated = True
                    self.stack_spent = (entry.detail, since)
                for name in names:
                    if name not in self.failed:
                        self.failed.append(name)
                    self.spent.setdefault(name, (entry.detail, since))
        now, wall = self.clock(), self.wall()
        ended = {e.attempt for e in entries if e.kind == "attempt" and e.attempt}
        for entry in entries:
            if entry.wall is None or entry.kind in ("recovered", "acknowledged"):
                continue
            if entry.kind == "begin" and entry.attempt in ended:
                continue  # counted by its end
            age = now - entry.at
            if age < -1.0 or abs((wall - entry.wall) - age) > 2.0:
                continue  # another clock (a reboot, or a fake clock): cannot place it in time
            if self._stack is not None:
                self._stack.charge(entry.at)
            for name in entry.restart_set:
                window = self._window(name)
                if window is not None:
                    window.charge(entry.at)

    # -- public --------------------------------------------------------------

    def managed(self) -> frozenset[str]:
        """The components the executor may restart: the control's, less those given up on or held
        stopped by a safe action (the planner makes a finding of those).

        The control's components are a cached set: once :meth:`refresh_managed` runs, this never
        waits for the control (a launcher's answer can take seconds), and raises
        :class:`~mbd.errors.StackUnavailableError` while the control has not yet answered.
        Without it, the first call asks the control."""
        known = self._components
        if known is None:
            if self._refresher is not None:
                problem = f": {self._components_problem}" if self._components_problem else ""
                raise StackUnavailableError(f"the process control has not yet said its components{problem}")
            known = self._learn_components()
        return known - set(self.failed) - set(self.held)

    def _learn_components(self) -> frozenset[str]:
        """Ask the control for its components, and keep the answer for :meth:`managed`."""
        known = frozenset(self.control.components())
        self._components, self._components_problem = known, ""
        return known

    def refresh_managed(self, period: float = MANAGED_REFRESH) -> None:
        """Keep the components of :meth:`managed` fresh on a thread of the executor's own, asking
        the control every ``period`` seconds (a failed question keeps the last answer);
        :meth:`close` ends it.  Calling it again does nothing."""
        if self._refresher is not None:
            return

        def refresh() -> None:
            while not self._closing.is_set():
                try:
                    self._learn_components()
                except Exception as error:  # the control is away or busy: the last answer stands
                    self._components_problem = f"{type(error).__name__}: {error}"
                self._closing.wait(period)

        self._refresher = threading.Thread(target=refresh, name="mbd-managed", daemon=True)
        self._refresher.start()

    def close(self) -> None:
        """End the executor's threads: the refresher, and wait (at most :data:`JOIN_TIMEOUT` s each)
        for a repair running now and the control calls still running."""
        self._closing.set()
        refresher, self._refresher = self._refresher, None
        if refresher is not None:
            refresher.join(JOIN_TIMEOUT)
        idle = self._lock.acquire(timeout=JOIN_TIMEOUT)  # a repair abandoned by its supervisor may run on
        try:
            with self._calls_lock:
                calls = list(self._calls)
            for thread in calls:
                thread.join(JOIN_TIMEOUT)
        finally:
            if idle:
                self._lock.release()

    def untried(self, candidates: Iterable[RestartSet]) -> tuple[RestartSet, ...]:
        """The candidates the history does not show as tried in the current episode, in order."""
        tried = self.history.tried_sets() if self.history is not None else frozenset()
        return tuple(c for c in candidates if frozenset(c) not in tried)

    def mark_recovered(self, at: float) -> None:
        """The system is healthy again: close the history's episode."""
        if self.history is not None:
            self.history.mark_recovered(at)

    def reset(self) -> None:
        """Leave the escalated state (an operator acknowledged it): budgets start afresh, and the
        components held stopped by a safe action are started again.  The history is not told
        (:meth:`acknowledge` records it)."""
        with self._lock:
            self._reset_locked()

    def _reset_locked(self) -> None:
        self.escalated = False
        self.failed = []
        self.stack_spent = None
        self.spent = {}
        held, self.held = self.held, []
        self._fresh_budgets()
        for name in held:
            try:
                self.control.start(name)
            except Exception as error:  # reported through the next repair's status
                self.event_errors.append(error)

    def escalation_reason(self) -> str:
        """Why repairs are refused, in one line (which budget, spent since when, how to
        acknowledge); empty when nothing is refused."""
        if self.stack_spent is not None:
            what, since = self.stack_spent
        elif self.spent:
            name = sorted(self.spent)[0]
            what, since = self.spent[name]
            if len(self.spent) > 1:
                what += f" (and {len(self.spent) - 1} more given up: {', '.join(sorted(self.spent)[1:])})"
        elif self.escalated or self.failed:
            what, since = "restart budget spent: " + (", ".join(self.failed) or "the stack"), self.wall()
        else:
            return ""
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(since))
        return f"{what}, since {stamp}; acknowledge with: {self.acknowledge_hint}"

    def acknowledge(self, by: str = "operator", at: float | None = None) -> str:
        """The operator's acknowledgement: recorded in the history (never deleted), then budgets
        start afresh and the next fault is repaired; returns the escalation it ended (may be empty)."""
        with self._lock:
            detail = self.escalation_reason()
            if self.history is not None:
                self.history.acknowledge(self.clock() if at is None else at, by, detail)
                self._acknowledged = len(self.history.acknowledgements())
            self._reset_locked()
        self._emit(Acknowledged(self.wall(), by, detail))
        return detail

    def check_acknowledged(self) -> bool:
        """Take up an acknowledgement another process recorded in the history since (``mbd history
        reset`` beside a running supervisor); True when one was.  Never waits for a repair."""
        if self.history is None or not self._lock.acquire(blocking=False):
            return False
        try:
            found = self._take_acknowledgement_locked()
        finally:
            self._lock.release()
        if found is not None:
            self._emit(Acknowledged(self.wall(), found.by, found.detail))
        return found is not None

    def _take_acknowledgement_locked(self) -> HistoryEntry | None:
        if self.history is None:
            return None
        try:
            self.history.reload()
        except Exception as error:  # a history that cannot be read now is read at the next look
            self.event_errors.append(error)
            return None
        acknowledgements = self.history.acknowledgements()
        if len(acknowledgements) <= self._acknowledged:
            return None
        self._acknowledged = len(acknowledgements)
        self._reset_locked()
        return acknowledgements[-1]

    def default_deadline(self, plan: RepairPlan) -> float:
        """How long a plan may take when the caller gives no deadline: the stop timeouts, the ready
        timeouts times the starts the budgets allow, and the actions' timeouts, plus 10 s."""
        total = 10.0
        for name in plan.stop_order:
            stop = self.policy.stop_timeout(name)
            total += (_STOP_GUESS if stop is None else stop) + 5.0
        for name in plan.start_order:
            budget = self.policy.budget(name)
            tries = 1 + (budget.restarts if budget is not None else 0)
            total += tries * (self._ready_timeout(name) + 5.0)
        total += sum(a.timeout + 1.0 for a in plan.actions)
        return total

    def execute(self, plan: RepairPlan, *, deadline: float | None = None) -> RepairReport:
        """Carry ``plan`` out: stop ``stop_order``, start ``start_order`` waiting for each, then the
        hardware ``actions``.  ``deadline`` is a time on the executor's clock (default: now plus
        :meth:`default_deadline`)."""
        with self._lock:
            return self._execute(plan, deadline)

    def resume(self) -> RepairReport | None:
        """Complete the attempt the history shows interrupted (begun, never ended), if any.

        Every component of its start order that is not running is started, in
        that order, and waited for; nothing is stopped.  The attempt is then
        recorded as ``completed`` (or ``failed``, ``timeout``, ``error``), so it
        is never taken up again.  None when nothing was interrupted."""
        if self.history is None:
            return None
        with self._lock:
            entry = self.history.interrupted()
            if entry is None:
                return None
            return self._resume(entry)

    # -- carrying a plan out ---------------------------------------------------

    def _execute(self, plan: RepairPlan, deadline: float | None) -> RepairReport:
        acknowledged = self._take_acknowledgement_locked()
        if acknowledged is not None:
            self._emit(Acknowledged(self.wall(), acknowledged.by, acknowledged.detail))
        now = self.clock()
        report = RepairReport(
            tuple(plan.chosen), Outcome.REPAIRED, now, now, attempt=os.urandom(6).hex()
        )  # 48 random bits, as uuid4().hex[:12]
        managed = set(self._learn_components())
        given_up = sorted((set(plan.chosen) & set(self.failed)) | (set(plan.chosen) & set(self.held)))
        if self.escalated or given_up or plan.empty:
            report.outcome = Outcome.REFUSED
            report.detail = (
                "the stack's restart budget was spent"
                if self.escalated
                else "given up on: " + ", ".join(given_up)
                if given_up
                else "nothing to repair"
            )
            self._step(report, StepKind.REFUSED, None, report.detail)
            if self.escalated or given_up:
                self._refused(plan, given_up)
            return report
        limit = now + self.default_deadline(plan) if deadline is None else deadline
        stop_order = [n for n in plan.stop_order if n in managed]
        start_order = [n for n in plan.start_order if n in managed]
        wall_start = self.wall()
        if self.history is not None:  # before the first stop: a kill from now on leaves it interrupted
            self.history.begin(report.attempt, plan.chosen, stop_order, start_order, now, wall_start)
        self._emit(RepairStarted(wall_start, report.attempt, tuple(stop_order), tuple(start_order)))
        try:
            self._charge_repair(plan)
            for wave in self._stop_waves(plan, stop_order):
                self._stop_wave(report, wave, limit)
            for wave in self._waves(plan, start_order):
                if report.outcome is Outcome.FAILED:
                    for name in wave:
                        self._step(
                            report,
                            StepKind.SKIPPED,
                            name,
                            "not started: " + ", ".join(report.failed) + " did not come up",
                        )
                    continue
                self._start_wave(report, wave, limit)
            for action in plan.actions:
                self._act(report, action, plan, limit)
        except _Escalation as spent:
            self._escalate(report, plan, spent, limit)
        except _Timeout as late:
            report.outcome, report.detail = Outcome.TIMEOUT, str(late)
            self._step(report, StepKind.TIMEOUT, None, report.detail)
            self._recover(report)
        except _ControlError as broken:
            report.outcome, report.detail = Outcome.ERROR, str(broken)
            self._step(report, StepKind.ERROR, None, report.detail)
            self._recover(report)
        return self._finish(report, wall_start)

    def refusal(self, components: Sequence[str]) -> RepairRefused | None:
        """The ``repair-refused`` event for a diagnosis naming ``components`` when a spent budget
        refuses their repair (the stack's, or theirs: given up on); None when nothing refuses it."""
        given_up = sorted(set(components) & (set(self.failed) | set(self.held)))
        if not self.escalated and not given_up:
            return None
        return self._refusal(tuple(components), given_up)

    def _refused(self, plan: RepairPlan, given_up: Sequence[str]) -> None:
        self._emit(self._refusal(tuple(plan.chosen), given_up))

    def _refusal(self, chosen: tuple[str, ...], given_up: Sequence[str]) -> RepairRefused:
        if self.stack_spent is not None or (self.escalated and not given_up):
            budget = "the stack"
            what, since = self.stack_spent or ("the stack's restart budget was spent", self.wall())
        else:
            name = given_up[0]
            budget = f"component {name}"
            what, since = self.spent.get(name, (f"{name} was given up on (a safe action stopped it)", self.wall()))
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(since))
        reason = f"{what}, since {stamp}; acknowledge with: {self.acknowledge_hint}"
        return RepairRefused(self.wall(), chosen, reason, budget, since, self.acknowledge_hint)

    def _resume(self, entry: HistoryEntry) -> RepairReport:
        now = self.clock()
        report = RepairReport(
            entry.restart_set,
            Outcome.COMPLETED,
            now,
            now,
            attempt=entry.attempt,
            detail="an interrupted repair completed",
        )
        wall_start = self.wall()
        limit = now + sum(self._ready_timeout(n) + 5.0 for n in entry.start_order) + 10.0
        managed = set(self._learn_components())
        self._emit(RepairStarted(wall_start, entry.attempt, (), entry.start_order))
        try:
            for name in entry.start_order:
                if name not in managed or name in self.failed or name in self.held:
                    continue
                status = self._call(f"status {name}", limit, self.control.status, name)
                if status.state is ProcessState.RUNNING:
                    # started by this attempt before it was interrupted (one host's monotonic clock)
                    if status.started_at is not None and status.started_at >= entry.at:
                        report.started.append(name)
                    continue
                if report.failed:
                    self._step(
                        report, StepKind.SKIPPED, name, "not started: " + ", ".join(report.failed) + " did not come up"
                    )
                    continue
                if not self._start_once(report, name, limit):
                    report.outcome = Outcome.FAILED
                    report.failed.append(name)
        except _Timeout as late:
            report.outcome, report.detail = Outcome.TIMEOUT, str(late)
            self._step(report, StepKind.TIMEOUT, None, report.detail)
        except _ControlError as broken:
            report.outcome, report.detail = Outcome.ERROR, str(broken)
            self._step(report, StepKind.ERROR, None, report.detail)
        return self._finish(report, wall_start)

    def _finish(self, report: RepairReport, wall_start: float) -> RepairReport:
        report.done_at = self.clock()
        if not report.detail and report.failed:
            report.detail = "did not come up: " + ", ".join(report.failed)
        if self.history is not None:
            self.history.record(
                report.restart_set,
                report.started_at,
                report.outcome,
                report.detail,
                wall_start,
                attempt=report.attempt,
                stopped=report.stopped,
                started=report.started,
                failed=report.failed,
            )
        self._emit(
            Repair(
                self.wall(),
                report.attempt,
                report.outcome,
                tuple(report.stopped),
                tuple(report.started),
                tuple(report.failed),
                wall_start,
                self.wall(),
                report.detail,
            )
        )
        return report

    # -- control calls, bounded by the deadline ----------------------------------

    def _call(self, what: str, limit: float, fn: Callable[..., T], *args: object) -> T:
        """``fn(*args)`` on a worker thread, waited for until ``limit`` on the executor's clock."""
        box: list[T] = []
        errors: list[BaseException] = []
        done = threading.Event()

        def run() -> None:
            try:
                box.append(fn(*args))
            except BaseException as error:  # handed to the repair
                errors.append(error)
            finally:
                done.set()
                with self._calls_lock:
                    self._calls.discard(threading.current_thread())

        thread = threading.Thread(target=run, name=f"mbd-repair-{what}", daemon=True)
        with self._calls_lock:
            self._calls.add(thread)
        thread.start()
        while not done.wait(self.poll):
            if self.clock() >= limit:
                raise _Timeout(f"{what} did not return before the repair's deadline")
        if errors:
            raise _ControlError(what, errors[0])
        return box[0]

    # -- steps ---------------------------------------------------------------

    def _emit(self, event: Event) -> None:
        if self.on_event is not None:
            try:
                self.on_event(event)
            except Exception as error:  # the log's problem, not the repair's
                self.event_errors.append(error)

    def _step(self, report: RepairReport, kind: StepKind, component: str | None, detail: str = "") -> None:
        report.steps.append(RepairStep(kind, component, self.clock(), detail))

    def _charge_repair(self, plan: RepairPlan) -> None:
        now = self.clock()
        if self._stack is not None and not self._stack.allows(now):
            raise _Escalation(self._stack.budget, None)
        for name in plan.start_order:
            window = self._window(name)
            if window is not None and not window.allows(now):
                raise _Escalation(window.budget, name)
        if self._stack is not None:
            self._stack.charge(now)
        for name in plan.start_order:
            window = self._window(name)
            if window is not None:
                window.charge(now)

    def _charge_retry(self, name: str) -> bool:
        """Count a retry of ``name``; False when the component has no budget (no retries then)."""
        window = self._window(name)
        if window is None:
            return False
        now = self.clock()
        if not window.allows(now):
            raise _Escalation(window.budget, name)
        window.charge(now)
        return True

    def _stop(self, report: RepairReport, name: str, limit: float, safe: bool = False, record: bool = True) -> None:
        """Stop ``name`` (``safe``: a safe action's stop), its two steps in the report."""
        asked, done = (StepKind.SAFE_STOP, StepKind.SAFE_STOPPED) if safe else (StepKind.STOP, StepKind.STOPPED)
        self._step(report, asked, name)
        status = self._call(f"stop {name}", limit, self.control.stop, name, self.policy.stop_timeout(name))
        self._step(report, done, name, status.detail)
        if record and name not in report.stopped:
            report.stopped.append(name)

    def _stop_wave(self, report: RepairReport, wave: Sequence[str], limit: float) -> None:
        """Stop the components of one wave together when the control can (``stop_many``)."""
        if len(wave) == 1 or not isinstance(self.control, BatchStop):
            for name in wave:
                self._stop(report, name, limit)
            return
        for name in wave:
            self._step(report, StepKind.STOP, name)
        timeouts = [self.policy.stop_timeout(name) for name in wave]
        statuses = self._call("stop " + " ".join(wave), limit, self.control.stop_many, list(wave), timeouts)
        for name, status in zip(wave, statuses):
            self._step(report, StepKind.STOPPED, name, status.detail)
            if name not in report.stopped:
                report.stopped.append(name)

    @staticmethod
    def _stop_waves(plan: RepairPlan, stop_order: Sequence[str]) -> list[list[str]]:
        """``stop_order`` cut into waves: the plan's start waves backwards (the components of
        one depend on none of each other, so they may stop together); one a wave when the
        plan has no waves or stops a component it does not start."""
        waves = [wave for wave in reversed(plan.start_waves)]
        if not waves or not set(stop_order) <= {name for wave in waves for name in wave}:
            return [[name] for name in stop_order]
        cut = [[name for name in stop_order if name in wave] for wave in waves]
        return [wave for wave in cut if wave]

    def _ready_timeout(self, name: str) -> float:
        try:
            default = float(self.control.ready_timeout(name))
        except Exception:  # a control that cannot say: the executor's default
            default = DEFAULT_READY_TIMEOUT
        return self.policy.ready_timeout(name, default)

    def _start_once(self, report: RepairReport, name: str, limit: float) -> bool:
        return self._begin_start(report, name, limit) and self._await_ready(report, name, limit)

    def _begin_start(self, report: RepairReport, name: str, limit: float) -> bool:
        """Ask the control to start ``name``; False when it could not even be started."""
        self._step(report, StepKind.START, name)
        status = self._call(f"start {name}", limit, self.control.start, name)
        if status.state is ProcessState.FAILED:
            self._step(report, StepKind.NOT_READY, name, status.detail)
            return False
        return True

    def _await_ready(self, report: RepairReport, name: str, limit: float) -> bool:
        """Wait for a started ``name`` to be ready (its ready timeout, within the deadline)."""
        timeout = self._ready_timeout(name)
        wait = max(0.0, min(timeout, limit - self.clock()))
        if self._call(f"wait_ready {name}", limit + 1.0, self.control.wait_ready, name, wait):
            self._step(report, StepKind.READY, name)
            if name not in report.started:
                report.started.append(name)
            return True
        if self.clock() >= limit:
            raise _Timeout(f"{name} was not ready before the repair's deadline")
        now_status = self._call(f"status {name}", limit, self.control.status, name)
        self._step(report, StepKind.NOT_READY, name, now_status.detail or f"not ready within {timeout:g} s")
        return False

    @staticmethod
    def _waves(plan: RepairPlan, start_order: Sequence[str]) -> list[list[str]]:
        """The plan's start waves, managed components only (one a wave when the plan has none)."""
        if not plan.start_waves:
            return [[name] for name in start_order]
        wanted = set(start_order)
        waves = [[name for name in wave if name in wanted] for wave in plan.start_waves]
        return [wave for wave in waves if wave]

    def _start_wave(self, report: RepairReport, wave: Sequence[str], limit: float) -> None:
        """Start every component of ``wave``, then wait for each (seed Section 6.5, in waves).

        The components of a wave depend on none of each other: they are all started
        before the first is waited for, so they come up together and the wave costs
        the slowest start, not the sum.  One that does not become ready is retried
        alone, within its budget, as :meth:`_start_until_ready` does.
        """
        if len(wave) == 1:
            self._start_until_ready(report, wave[0], limit)
            return
        begun = [name for name in wave if self._begin_start(report, name, limit)]
        for name in wave:
            if name in begun and self._await_ready(report, name, limit):
                continue
            self._start_until_ready(report, name, limit, tried=True)

    def _start_until_ready(self, report: RepairReport, name: str, limit: float, tried: bool = False) -> None:
        """Start ``name`` until it is ready or its budget is spent (``tried``: a start failed already)."""
        while tried or not self._start_once(report, name, limit):
            tried = False
            if not self._charge_retry(name):
                report.outcome = Outcome.FAILED
                report.failed.append(name)
                self._step(report, StepKind.FAILED, name, "did not become ready; no restart budget to retry it")
                return
            self._step(report, StepKind.RETRY, name)
            self._stop(report, name, limit, record=False)

    def _act(self, report: RepairReport, action: RepairAction, plan: RepairPlan, limit: float) -> None:
        self._step(report, StepKind.ACTION, action.component, action.action)
        if action.kind == "safe-stop":
            acted = self._safe_stop(report, plan, limit)
            outcome, detail = "done", "stopped " + " ".join(acted) if acted else "nothing to stop"
        elif action.kind == "command":
            outcome, detail = run_action_command(action.command, max(0.0, min(limit - self.clock(), action.timeout)))
        elif self.actions is None:
            outcome, detail = "failed", "no action control to carry it out"
        else:
            try:
                detail = self._call(
                    f"{action.action} {action.component}",
                    min(limit, self.clock() + action.timeout),
                    self.actions.act,
                    action,
                    action.timeout,
                )
                outcome = "done"
            except _Timeout:
                outcome, detail = "failed", f"no answer within {action.timeout:g} s"
            except _ControlError as broken:
                outcome, detail = "failed", str(broken.error)
        report.actions.append((action.component, action.action, outcome))
        if outcome != "done":
            report.outcome = Outcome.FAILED
            report.failed.append(action.component)
        self._emit(Action(self.wall(), action.component, action.action, outcome, detail))

    def _safe_stop(self, report: RepairReport, plan: RepairPlan, limit: float) -> list[str]:
        """Take every safe action of the policy; the components stopped (held stopped until reset)."""
        managed = set(self._learn_components())
        acted: list[str] = []
        for safe in self.policy.safe_actions:
            names: Sequence[str] = safe.components if safe.kind == "stop" else plan.stop_order
            for name in names:
                if name in managed and name not in acted:
                    try:
                        self._stop(
                            report, name, max(limit, self.clock() + self.recovery_timeout), safe=True, record=False
                        )
                    except (_Timeout, _ControlError) as error:
                        self._step(report, StepKind.ERROR, name, str(error))
                        continue
                    acted.append(name)
                    if name not in self.held and name not in self.failed:
                        self.held.append(name)
        return acted

    def _escalate(self, report: RepairReport, plan: RepairPlan, spent: _Escalation, limit: float) -> None:
        budget = spent.budget
        what = f"component {spent.component}" if spent.component else "the stack"
        detail = f"restart budget of {what} spent: {budget.restarts} restarts within {budget.within:g} s"
        self._step(report, StepKind.BUDGET_SPENT, spent.component, detail)
        report.outcome = Outcome.ESCALATED
        since = self.wall()
        if spent.component is None:
            self.escalated = True
            self.stack_spent = (detail, since)
        failed = [spent.component] if spent.component else list(plan.start_order)
        for name in failed:
            if name not in self.failed:
                self.failed.append(name)
            self.spent.setdefault(name, (detail, since))
            if name in self.held:
                self.held.remove(name)
            report.failed.append(name)
        acted = self._safe_stop(report, plan, limit)
        for name in failed:
            try:
                self._call(
                    f"mark_failed {name}",
                    self.clock() + self.recovery_timeout,
                    self.control.mark_failed,
                    name,
                    f"restart budget spent ({budget.restarts} within {budget.within:g} s)",
                )
            except (_Timeout, _ControlError) as error:
                self._step(report, StepKind.ERROR, name, str(error))
            self._step(report, StepKind.FAILED, name, f"restart budget of {what} spent")
        report.detail = detail
        kinds = ", ".join(a.kind for a in self.policy.safe_actions) or "none"
        self._emit(Escalation(self.wall(), spent.component or "", kinds, tuple(acted), detail))

    def _recover(self, report: RepairReport) -> None:
        """After a timeout or an error: start again every component this repair stopped and did not
        start, in the order they were stopped reversed, each waited for, within the recovery timeout."""
        limit = self.clock() + self.recovery_timeout
        for name in reversed(report.stopped):
            if name in report.started:
                continue
            self._step(report, StepKind.RECOVER, name)
            try:
                if self._start_once(report, name, limit):
                    continue
            except (_Timeout, _ControlError) as error:
                self._step(report, StepKind.ERROR, name, str(error))
            if name not in report.failed:
                report.failed.append(name)


def run_action_command(command: str, timeout: float) -> tuple[str, str]:
    """Run an ``<action kind="command">``: (``done``, its last output line) when it exits 0
    within ``timeout`` seconds, else (``failed``, why); no shell, output bounded."""
    import shlex
    import subprocess

    try:
        finished = subprocess.run(shlex.split(command), capture_output=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return "failed", f"no end within {timeout:g} s"
    except OSError as error:
        return "failed", f"cannot run {command[:80]!r}: {error.strerror}"
    text = (finished.stdout or finished.stderr or b"").decode(errors="replace")[-4000:].strip()
    last = text.splitlines()[-1][:200] if text else ""
    if finished.returncode != 0:
        return "failed", f"exit {finished.returncode}" + (f": {last}" if last else "")
    return "done", last or "exit 0"
