"""The supervisor's loop: the tick, the repair worker, the stop signal, the Zenoh side.

:class:`SupervisorLoop` drives a :class:`~mbd.supervision.supervisor.Supervisor`
(the pure state machine) with an :class:`~mbd.supervision.source.ObservationSource`
(seed Section 6.3: check every observer on a regular basis) and carries the plans
it hands out with the repair executor on one worker thread (Section 6.4), so that
observing never stops while a repair runs.  Every event goes to the
:class:`~mbd.supervision.events.EventLog` and, with a Zenoh session, is published
on ``<prefix>/events``; a finding also on ``<prefix>/findings`` (the planner
subscribes there: seed Section 7.4); ``<prefix>/health`` answers the verdict of
:func:`mbd.supervision.health.assess`.

Cost on an idle system: the supervisor is asked only when an observation changed
or its own deadline came; the source's observers are evaluated lazily.

:meth:`SupervisorLoop.request_stop` (SIGTERM/SIGINT in ``mbd supervise``) ends
the loop: a running repair is given ``finish_timeout`` seconds to finish, and the
:class:`~mbd.supervision.events.Stopped` event says whether it ``finished`` or was
``abandoned`` (a restarted supervisor completes it from the history).
"""

from __future__ import annotations

import json
import os
import queue
import threading
import time
from typing import Any, Callable, Mapping

from mbd.models.model import Model
from mbd.repair.planner import RepairPlan
from mbd.supervision.events import (
    Event,
    EventKind,
    EventLog,
    Started,
    Stopped,
    event_to_json,
)
from mbd.supervision.health import Health, assess
from mbd.supervision.source import ObservationSource
from mbd.supervision.supervisor import Phase, Supervisor

__all__ = ["SupervisorLoop", "run_supervisor", "DEFAULT_PREFIX", "DEFAULT_TICK"]

DEFAULT_PREFIX = "robot/supervisor"
#: Seconds between two evaluations of the observers.
DEFAULT_TICK = 0.05


class SupervisorLoop:
    """One supervisor at work: observe, decide, repair, publish; :meth:`run` until stopped."""

    def __init__(
        self,
        supervisor: Supervisor,
        source: ObservationSource,
        log: EventLog,
        *,
        executor: Any = None,
        control: Any = None,
        session: Any = None,
        prefix: str = DEFAULT_PREFIX,
        tick: float = DEFAULT_TICK,
        clock: Callable[[], float] = time.monotonic,
        finish_timeout: float = 30.0,
        repair_deadline: float | None = None,
    ) -> None:
        self.supervisor = supervisor
        self.source = source
        self.log = log
        self.executor = executor
        self.control = control
        self.session = session
        self.prefix = prefix.rstrip("/")
        self.tick = tick
        self.clock = clock
        self.finish_timeout = finish_timeout
        self.repair_deadline = repair_deadline
        self._stop = threading.Event()
        self._reason = ""
        self._worker: threading.Thread | None = None
        self._outcome: tuple[Any, BaseException | None] | None = None
        self._queries: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._declared: list[Any] = []
        self._publishers: dict[str, Any] = {}
        if session is not None:
            self._declare(session)

    # -- Zenoh -------------------------------------------------------------------
    def _declare(self, session: Any) -> None:
        for name in ("events", "findings"):
            self._publishers[name] = session.declare_publisher(f"{self.prefix}/{name}")
        self._declared.append(session.declare_queryable(f"{self.prefix}/health", self._queries.put))
        self.log.subscribe(self._publish)
        # asking the process control can take seconds: never on the loop's thread
        threading.Thread(target=self._answer_queries, name="mbd-health", daemon=True).start()

    def _publish(self, event: Event) -> None:
        line = event_to_json(event)
        events = self._publishers.get("events")
        if events is not None:
            events.put(line)
        if event.KIND is EventKind.FINDING and "findings" in self._publishers:
            self._publishers["findings"].put(line)

    def _answer_queries(self) -> None:
        while True:
            query = self._queries.get()
            if query is None:
                return
            try:
                query.reply(query.key_expr, json.dumps(self.health().to_json()))
            except Exception:  # a query that went away is not the supervisor's problem
                pass
            finally:
                try:
                    query.drop()
                except Exception:
                    pass

    def close(self) -> None:
        self._queries.put(None)
        for declared in [*self._declared, *self._publishers.values()]:
            try:
                declared.undeclare()
            except Exception:
                pass
        self._declared, self._publishers = [], {}

    # -- health ------------------------------------------------------------------
    def health(self) -> Health:
        """The system's health now (:func:`mbd.supervision.health.assess`)."""
        sup = self.supervisor
        values = dict(sup.values)
        consistent = sup.consistent  # kept by the loop's thread; the diagnoser is not shared
        statuses: list[Any] = []
        if sup.phase is not Phase.MONITORING:  # the control is busy repairing: not healthy yet
            return assess(values, consistent, (), sup.phase.value, sup.diagnoser.theory)
        if self.control is not None:
            try:
                listing = getattr(self.control, "statuses", None)
                statuses = list(listing()) if callable(listing) else [self.control.status(c) for c in self.control.components()]
            except Exception as error:
                return Health(False, sup.phase.value, components=(f"process control: {error}",))
        return assess(values, consistent, statuses, sup.phase.value, sup.diagnoser.theory)

    # -- the loop ----------------------------------------------------------------
    def request_stop(self, reason: str = "stop requested") -> None:
        """End :meth:`run` (safe from a signal handler or another thread)."""
        self._reason = self._reason or reason
        self._stop.set()

    def resume(self) -> None:
        """Complete a repair an earlier supervisor left half done (the executor's history)."""
        resume = getattr(self.executor, "resume", None)
        if callable(resume):
            report = resume()
            if report is not None:
                self.supervisor.phase = Phase.REPAIRING
                self.supervisor.repair_done(self.clock(), report)

    def _start_repair(self, plan: RepairPlan) -> None:
        deadline = None if self.repair_deadline is None else self.clock() + self.repair_deadline

        def work() -> None:
            try:
                try:
                    report = self.executor.execute(plan, deadline=deadline)
                except TypeError:  # an executor without deadlines
                    report = self.executor.execute(plan)
                self._outcome = (report, None)
            except BaseException as error:  # recorded, never fatal to the supervisor
                self._outcome = (None, error)

        self._outcome = None
        self._worker = threading.Thread(target=work, name="mbd-repair", daemon=True)
        self._worker.start()

    def _poll_repair(self, now: float) -> bool:
        """Hand a finished repair's report to the supervisor; True when one finished."""
        if self._worker is None or self._worker.is_alive():
            return False
        self._worker = None
        report, error = self._outcome or (None, RuntimeError("the repair ended without a report"))
        self._outcome = None
        self.supervisor.repair_done(now, report, error)
        return True

    def step(self, now: float) -> None:
        """One tick: evaluate the observers, then ask the supervisor if anything is due."""
        sup = self.supervisor
        changes = self.source.step(now)
        finished = self._poll_repair(now)
        due = sup.next_wakeup()
        if changes or finished or (due is not None and now >= due):
            observed: Mapping[str, bool | None] = {c.atom: c.value for c in changes}
            plan = sup.update(observed, now)
            if plan is not None:
                if self.executor is None:
                    sup.repair_done(now, error=RuntimeError("no repair executor"))
                else:
                    self._start_repair(plan)

    def run(self, duration: float | None = None) -> str:
        """Run until stopped or ``duration`` seconds passed; returns why it ended."""
        start = self.clock()
        next_tick = start
        try:
            while not self._stop.is_set():
                now = self.clock()
                if duration is not None and now - start >= duration:
                    self._reason = self._reason or "duration reached"
                    break
                self.step(now)
                next_tick += self.tick
                delay = next_tick - self.clock()
                if delay < 0:
                    next_tick = self.clock()
                    delay = 0.0
                self._stop.wait(delay)
        finally:
            repair = "none"
            if self._worker is not None:
                self._worker.join(self.finish_timeout)
                repair = "abandoned" if self._worker.is_alive() else "finished"
                if repair == "finished":
                    self._poll_repair(self.clock())
            self.supervisor.stop()
            self.log.append(Stopped(round(self.supervisor.epoch + self.clock(), 6),
                                    reason=self._reason or "stopped", repair=repair))
        return self._reason


def run_supervisor(
    model: Model,
    source: ObservationSource,
    control: Any = None,
    *,
    events: EventLog | str | os.PathLike[str] | None = None,
    history: Any = None,
    stable: float | None = None,
    dry_run: bool = False,
    duration: float | None = None,
    session: Any = None,
    tick: float = DEFAULT_TICK,
    clock: Callable[[], float] = time.monotonic,
    stop: threading.Event | None = None,
    model_name: str = "",
    stack: Any = None,
) -> EventLog:
    """Supervise ``model``'s system: observations from ``source``, repairs through ``control``.

    ``control`` is a :class:`~mbd.repair.process_control.ProcessControl` (None:
    diagnose and report only); ``history`` a path or a
    :class:`~mbd.repair.history.RepairHistory`; ``stable`` the seed's fixed window in
    seconds (None: adaptive); ``stack`` the :class:`~mbd.repair.stack.StackIdentity`
    supervised (None: the launcher does not say).  Runs until ``duration`` passed or
    ``stop`` is set; returns the event log.
    """
    from mbd.repair.executor import RepairExecutor
    from mbd.repair.history import RepairHistory
    from mbd.repair.policy import parse_policy

    log = events if isinstance(events, EventLog) else EventLog(events)
    epoch = time.time() - clock()
    if history is not None and not isinstance(history, RepairHistory):
        history = RepairHistory(history)
    executor = None
    managed: Callable[[], frozenset[str]] | None = None
    if control is not None:
        def to_log(event: Event) -> None:
            log.append(event)

        executor = RepairExecutor(control, parse_policy(model), history, clock=clock, on_event=to_log)
        managed = executor.managed
    supervisor = Supervisor(model, emit=log.append, history=history, managed=managed, stable=stable,
                            settle_times=source.settle_times(), dry_run=dry_run, epoch=epoch)
    loop = SupervisorLoop(supervisor, source, log, executor=executor, control=control, session=session,
                          tick=tick, clock=clock)
    log.append(Started(round(epoch + clock(), 6), model=model_name or model.name, pid=os.getpid(),
                       stable="auto" if stable is None else f"{stable:g}", dry_run=dry_run,
                       stack=stack.key() if stack is not None else ""))
    if history is not None:  # a recovery closes the history's episode
        def on_recovered(event: Event) -> None:
            if event.KIND is EventKind.RECOVERED:
                if executor is not None:
                    executor.mark_recovered(clock())
                else:
                    history.mark_recovered(clock())

        log.subscribe(on_recovered)
    watcher = None
    if stop is not None:
        def watch(event: threading.Event) -> None:
            event.wait()
            loop.request_stop("stop requested")

        watcher = threading.Thread(target=watch, args=(stop,), daemon=True)
        watcher.start()
    try:
        loop.resume()
        loop.run(duration)
    finally:
        loop.close()
    return log
