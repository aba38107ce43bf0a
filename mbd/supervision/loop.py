"""The supervisor's loop: the tick, the repair worker, the stop signal, the Zenoh side.

:class:`SupervisorLoop` drives a :class:`~mbd.supervision.supervisor.Supervisor`
(the pure state machine) with an :class:`~mbd.supervision.source.ObservationSource`
(seed Section 6.3: check every observer on a regular basis) and carries the plans
it hands out with the repair executor on one worker thread (Section 6.4), so that
observing never stops while a repair runs.  Every event goes to the
:class:`~mbd.events.EventLog` and, with a Zenoh session, is published
on ``<prefix>/events``; a finding also on ``<prefix>/findings`` (the planner
subscribes there: seed Section 7.4); ``<prefix>/health`` answers the verdict of
:func:`mbd.health.assess` with the escalation in force;
``<prefix>/history/reset`` records the operator's acknowledgement of an
escalation (the control identities only) and ``<prefix>/history/show`` answers
the stack's attempts, escalations and acknowledgements (docs/repair.md).
:func:`mbd.health.assess`.  For a fleet view (:mod:`mbd.fleet`) the
supervisor holds the liveliness token ``<prefix>/alive`` and publishes its status
(the verdict with the phase, :func:`status_json`) on ``<prefix>/status`` within
:data:`STATUS_DELAY` of every event and at least every :data:`STATUS_PERIOD`, so a
supervisor that falls silent is told from a healthy one.

Cost on an idle system: the supervisor is asked only when an observation changed
or its own deadline came; the source's observers are evaluated lazily.  A
:class:`~mbd.supervision.source.WakingSource` (the observer agent's, whose observers
run beside the data) calls back on each arriving change, and the loop then sleeps
until a change, its own next deadline or a finished repair instead of ticking.

The loop's thread never waits for the network: the components the executor may
restart are its cached set (:meth:`~mbd.supervision.repairer.Repairer.managed`,
refreshed on the executor's own thread), the process control's listing is asked on
the health thread.  Every thread the loop starts (health answers, status samples,
the repair worker, the stop watcher) is joined by :meth:`SupervisorLoop.close`.

:meth:`SupervisorLoop.request_stop` (SIGTERM/SIGINT in ``mbd supervise``) ends
the loop: a running repair is given ``finish_timeout`` seconds to finish, and the
:class:`~mbd.events.Stopped` event says whether it ``finished`` or was
``abandoned`` (a restarted supervisor completes it from the history).
"""

from __future__ import annotations

import dataclasses
import json
import os
import queue
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol

from mbd.errors import StackError
from mbd.events import (
    Diagnosis,
    Event,
    EventKind,
    EventLog,
    Finding,
    Started,
    Stopped,
    event_to_json,
)
from mbd.health import Health, assess, software_observations
from mbd.models.model import Model
from mbd.repair.planner import RepairPlan
from mbd.repair.process_control import ComponentStatus, ProcessControl
from mbd.supervision.repairer import Repairer
from mbd.supervision.source import ObservationSource, WakingSource
from mbd.supervision.stop import SignalSafeEvent, StopRequest
from mbd.supervision.supervisor import Phase, Supervisor
from mbd.systemd.notify import Notifier

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.executor import RepairReport
    from mbd.repair.history import RepairHistory
    from mbd.repair.stack import StackIdentity
    from mbd.supervision.reachability import StackProbe

__all__ = [
    "SupervisorLoop",
    "run_supervisor",
    "status_json",
    "DEFAULT_PREFIX",
    "DEFAULT_TICK",
    "STATUS_PERIOD",
    "STATUS_DELAY",
]

DEFAULT_PREFIX = "robot/supervisor"
#: Seconds between two evaluations of the observers.
DEFAULT_TICK = 0.05
#: Seconds between two looks at the history for an operator's acknowledgement.
ACKNOWLEDGE_PERIOD = 1.0
#: Seconds between two status samples when nothing happens (the fleet view's heartbeat).
STATUS_PERIOD = 1.0
#: Most seconds between an event and the status sample that follows it.
STATUS_DELAY = 0.1
#: Seconds a status sample with nothing changed (the heartbeat) reuses the last component
#: listing instead of asking the process control again; a sample after an event asks.
STATUS_LISTING_REUSE = 5.0


def status_json(health: Health, at: float, live_view: str = "") -> str:
    """One status sample: ``{"at": UNIX_SECONDS, "healthy": bool, "phase": ..., "reason": ..., "health": {...},
    "live_view": URL}`` (``live_view`` empty when the supervisor serves none)."""
    return json.dumps(
        {
            "at": at,
            "healthy": health.healthy,
            "phase": health.phase,
            "reason": health.reason(),
            "health": health.to_json(),
            "live_view": live_view,
        }
    )


#: Health queries waiting to be answered; one more is answered "busy" at once.
HEALTH_QUEUE = 64
#: Seconds one health verdict is reused for the next queries.
HEALTH_REUSE = 0.1
#: Seconds the last component listing stands in for one the process control cannot give now.
STATUS_STALE = 5.0
#: With a source that wakes the loop on each change, the longest sleep without one.
IDLE_WAIT = 1.0
#: Seconds :meth:`SupervisorLoop.close` waits for each of the loop's threads to end.
JOIN_TIMEOUT = 5.0


class SupervisorLoop:
    """One supervisor at work: observe, decide, repair, publish; :meth:`run` until stopped."""

    def __init__(
        self,
        supervisor: Supervisor,
        source: ObservationSource,
        log: EventLog,
        *,
        executor: Repairer | None = None,
        control: ProcessControl | None = None,
        session: Any = None,
        prefix: str = DEFAULT_PREFIX,
        tick: float = DEFAULT_TICK,
        clock: Callable[[], float] = time.monotonic,
        finish_timeout: float = 30.0,
        repair_deadline: float | None = None,
        notifier: Notifier | None = None,
        history: RepairHistory | None = None,
        live_view: str = "",
        probe: StackProbe | None = None,
    ) -> None:
        self.supervisor = supervisor
        self.live_view = live_view
        self.history = history if history is not None or executor is None else executor.history
        self._looked = float("-inf")
        self._reconsider = threading.Event()  # an acknowledgement came: diagnose the standing picture again
        self.probe = probe
        self._held = False
        self._silences = 0
        self._began: float | None = None  # the first tick: what was seen before is not yet seen
        try:
            self._expected = tuple(source.settle_times())
        except Exception:  # a source that cannot say what it observes: what it reports is all
            self._expected = ()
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
        self._stop = SignalSafeEvent()
        #: Set by a stop request, a finished repair and (a source that can) each arriving change.
        self._wake = SignalSafeEvent()
        self._unlisten: Callable[[], None] | None = None
        self._woken_by_source = isinstance(source, WakingSource)
        if isinstance(source, WakingSource):
            source.wake_on_change(self._wake.set)
        self._reason = ""
        self._worker: threading.Thread | None = None
        #: The loop's own threads (health answers, status samples, stop watcher): joined on close.
        self._threads: list[threading.Thread] = []
        self._outcome: tuple[RepairReport | None, BaseException | None] | None = None
        self._queries: queue.Queue[Any] = queue.Queue(maxsize=HEALTH_QUEUE)
        self._closing = threading.Event()
        self._verdict: tuple[float, Health] | None = None
        self._statuses: tuple[float, list[ComponentStatus]] | None = None  # the last listing the control gave
        self._declared: list[Any] = []
        self._publishers: dict[str, Any] = {}
        self.notifier = notifier
        self._last_diagnosis = ""
        if notifier is not None:
            log.subscribe(self._note_diagnosis)
        self._changed = threading.Event()
        self._closed = threading.Event()
        if session is not None:
            self._declare(session)

    # -- Zenoh -------------------------------------------------------------------
    def _declare(self, session: Any) -> None:
        for name in ("events", "findings"):
            self._publishers[name] = session.declare_publisher(f"{self.prefix}/{name}")
        self._publishers["status"] = session.declare_publisher(f"{self.prefix}/status")
        self._declared.append(session.declare_queryable(f"{self.prefix}/health", self._enqueue_query))
        for operation in ("reset", "show"):
            self._declared.append(
                session.declare_queryable(
                    f"{self.prefix}/history/{operation}", lambda query, op=operation: self._enqueue_query((op, query))
                )
            )
        if self.executor is not None:
            self.executor.acknowledge_hint += f" (or a query on {self.prefix}/history/reset)"
        self._declared.append(session.liveliness().declare_token(f"{self.prefix}/alive"))
        self.log.subscribe(self._publish)
        # asking the process control can take seconds: never on the loop's thread
        self._own(self._answer_queries, "mbd-health")
        self._own(self._publish_status, "mbd-status")

    def _own(self, target: Callable[[], None], name: str) -> threading.Thread:
        """Start ``target`` on a thread of the loop's, joined by :meth:`close`."""
        thread = threading.Thread(target=target, name=name, daemon=True)
        self._threads.append(thread)
        thread.start()
        return thread

    def watch(self, stop: threading.Event) -> None:
        """End :meth:`run` when ``stop`` is set: at once for a :class:`~mbd.supervision.stop.StopRequest`
        (it tells the loop), else within 0.1 s (a thread of the loop's polls it, ended by :meth:`close`)."""
        if isinstance(stop, StopRequest):
            self._unlisten = stop.listen(lambda: self.request_stop("stop requested"))
            return

        def wait() -> None:
            while not self._closed.is_set():
                if stop.wait(0.1):
                    self.request_stop("stop requested")
                    return

        self._own(wait, "mbd-stop-watch")

    def _publish(self, event: Event) -> None:
        line = event_to_json(event)
        events = self._publishers.get("events")
        if events is not None:
            events.put(line)
        if event.KIND is EventKind.FINDING and "findings" in self._publishers:
            self._publishers["findings"].put(line)
        self._changed.set()

    def _publish_status(self) -> None:
        from mbd.supervision.memory import HEAP_TRIM_PERIOD, trim_heap

        next_trim = time.monotonic() + HEAP_TRIM_PERIOD
        while not self._closed.is_set():
            self._changed.wait(STATUS_PERIOD)
            if self._closed.is_set():
                return
            changed = self._changed.is_set()
            self._closed.wait(STATUS_DELAY if changed else 0)  # the events of one step together
            self._changed.clear()
            publisher = self._publishers.get("status")
            if publisher is None:
                return
            try:
                health = self.health(reuse_listing=0.0 if changed else STATUS_LISTING_REUSE)
                publisher.put(status_json(health, time.time(), self.live_view))
            except Exception:  # a closed session: the loop is ending
                return
            if time.monotonic() >= next_trim:  # what the run freed, back to the system
                trim_heap()
                next_trim = time.monotonic() + HEAP_TRIM_PERIOD

    def _enqueue_query(self, query: Any) -> None:
        """Queue a health query, or answer "busy" at once when :data:`HEALTH_QUEUE` wait already."""
        try:
            self._queries.put_nowait(query)
            return
        except queue.Full:
            pass
        target = query[1] if isinstance(query, tuple) else query  # (operation, query) for the history ones
        try:
            target.reply(
                target.key_expr,
                json.dumps({"error": f"the supervisor is busy: {HEALTH_QUEUE} queries are queued; try again"}),
            )
        except Exception:
            pass
        finally:
            try:
                target.drop()
            except Exception:
                pass

    def _answer_queries(self) -> None:
        while not self._closing.is_set():
            try:
                query = self._queries.get(timeout=0.5)
            except queue.Empty:
                continue
            if query is None:
                return
            operation = "health"
            if isinstance(query, tuple):
                operation, query = query
            try:
                if operation == "reset":
                    answer = self.acknowledge("a query on " + str(query.key_expr))
                elif operation == "show":
                    answer = self.history_summary()
                else:
                    answer = self._answered_health().to_json()
                query.reply(query.key_expr, json.dumps(answer))
            except Exception:  # a query that went away is not the supervisor's problem
                pass
            finally:
                try:
                    query.drop()
                except Exception:
                    pass

    def close(self) -> None:
        """Undeclare the Zenoh side and join every thread the loop started (each for at most
        :data:`JOIN_TIMEOUT` seconds; a repair still running was given ``finish_timeout`` by
        :meth:`run`)."""
        self._closed.set()
        self._changed.set()
        self._closing.set()
        if self._unlisten is not None:
            self._unlisten()
            self._unlisten = None
        try:
            self._queries.put_nowait(None)
        except queue.Full:
            pass
        for declared in [*self._declared, *self._publishers.values()]:
            try:
                declared.undeclare()
            except Exception:
                pass
        self._declared, self._publishers = [], {}
        current = threading.current_thread()
        for thread in self._threads:
            if thread is not current:
                thread.join(JOIN_TIMEOUT)
        self._threads = [t for t in self._threads if t.is_alive()]
        if self._worker is not None and self._worker is not current:
            self._worker.join(JOIN_TIMEOUT)

    # -- the service manager (sd_notify) -----------------------------------------
    def _note_diagnosis(self, event: Event) -> None:
        if event.KIND in (EventKind.DIAGNOSIS, EventKind.FINDING):
            diagnoses = event.diagnoses if isinstance(event, (Diagnosis, Finding)) else ()
            shown = " or ".join("{" + ", ".join(d) + "}" for d in diagnoses)
            stamp = time.strftime("%H:%M:%S", time.localtime(event.at))
            self._last_diagnosis = f"last diagnosis {shown} at {stamp}"

    def status_line(self) -> str:
        """The one-line status the service manager shows: the phase and the last diagnosis."""
        return "; ".join(part for part in (self.supervisor.phase.value, self._last_diagnosis) if part)

    def _notify(self, now: float) -> None:
        """Readiness once every observer reported; the status; the watchdog ping of this turn."""
        notifier = self.notifier
        if notifier is None:
            return
        if not notifier.ready_sent:
            waiting = sorted(set(self.source.settle_times()) - set(self.source.known()))
            if waiting:
                shown = ", ".join(waiting[:4]) + (f" and {len(waiting) - 4} more" if len(waiting) > 4 else "")
                notifier.status(f"starting: waiting for the first report of {shown}")
            else:
                notifier.ready(self.status_line())
        else:
            notifier.status(self.status_line())
        notifier.keepalive(now)

    # -- health ------------------------------------------------------------------
    def escalation(self) -> str:
        """Why repairs are refused now ("" when they are not)."""
        return self.executor.escalation_reason() if self.executor is not None else ""

    def _answered_health(self) -> Health:
        """The verdict for a health query: one is reused for :data:`HEALTH_REUSE` seconds, so a
        flood of queries costs the process control at most one listing per period."""
        now = time.monotonic()
        cached = self._verdict
        if cached is not None and 0 <= now - cached[0] < HEALTH_REUSE:
            return cached[1]
        verdict = self.health()
        self._verdict = (now, verdict)
        return verdict

    def health(self, reuse_listing: float = 0.0) -> Health:
        """The system's health now (:func:`mbd.health.assess`), saying when events are dropped;
        a component listing younger than ``reuse_listing`` seconds is reused (the heartbeat)."""
        verdict = self._health(reuse_listing)
        dropping = self.log.dropping
        return dataclasses.replace(verdict, events_dropped=dropping) if dropping else verdict

    def _health(self, reuse_listing: float = 0.0) -> Health:
        """The verdict of :func:`~mbd.health.assess`, with the escalation in force."""
        sup = self.supervisor
        values = dict(sup.values)
        now, began = self.clock(), self._began
        for atom in self._expected:  # never seen, or not yet for as long as its observer needs: unknown
            if atom not in values or began is None or now - began < sup.window.settle(atom):
                values[atom] = None
        consistent = sup.standing(now)  # kept by the loop's thread; a passing inconsistency is no verdict
        statuses: list[ComponentStatus] = []
        escalated = self.escalation()
        if self.probe is not None and not self.probe.answering():  # nothing known while the stack is silent
            return Health(False, "stack-unavailable", unknown=tuple(sorted(values)), escalated=escalated)
        if sup.phase is not Phase.MONITORING:  # the control is busy repairing: not healthy yet
            verdict = assess(values, consistent, (), sup.phase.value, theory=sup.diagnoser.theory)
        elif (
            self.control is not None and self._statuses is not None and self.clock() - self._statuses[0] < reuse_listing
        ):
            statuses = self._statuses[1]
            verdict = assess(values, consistent, statuses, sup.phase.value, theory=sup.diagnoser.theory)
        elif self.control is not None:
            try:
                statuses = list(self.control.statuses())
                self._statuses = (self.clock(), statuses)
            except Exception as error:
                # a launcher too busy to answer (a flood of status queries) does not change the
                # verdict: the last listing stands for STATUS_STALE seconds
                last = self._statuses
                # it is there (busy, or the probe's own lane answers), only flooded or slow: its
                # processes are published all the same, and the last listing stands
                there = "busy" in str(error) or (self.probe is not None and self.probe.answering())
                if last is None or (not there and self.clock() - last[0] > STATUS_STALE):
                    return Health(
                        False, sup.phase.value, components=(f"process control: {error}",), escalated=escalated
                    )
                statuses = last[1]
            verdict = assess(values, consistent, statuses, sup.phase.value, theory=sup.diagnoser.theory)
        else:
            verdict = assess(values, consistent, statuses, sup.phase.value, theory=sup.diagnoser.theory)
        return dataclasses.replace(verdict, escalated=escalated)

    # -- the operator's acknowledgement ------------------------------------------
    def acknowledge(self, by: str) -> dict[str, Any]:
        """Record the operator's acknowledgement (the ``<prefix>/history/reset`` query)."""
        if self.executor is not None:
            ended = self.executor.acknowledge(by)
            self._reconsider.set()
        elif self.history is not None:
            ended = ""
            self.history.acknowledge(self.clock(), by)
        else:
            return {"error": "this supervisor keeps no repair history"}
        return {
            "acknowledged": True,
            "ended": ended,
            "stack": (self.history.stack if self.history is not None else None) or "",
        }

    def history_summary(self) -> dict[str, Any]:
        """The stack's attempts, escalations and acknowledgements (the ``<prefix>/history/show`` query)."""
        from mbd.repair.history_view import summary

        if self.history is None:
            return {"error": "this supervisor keeps no repair history"}
        self.history.reload()
        return summary(self.history, self.escalation())

    # -- the loop ----------------------------------------------------------------
    def request_stop(self, reason: str = "stop requested") -> None:
        """End :meth:`run` (safe from a signal handler or another thread: mbd.supervision.stop)."""
        self._reason = self._reason or reason
        self._stop.set()
        self._wake.set()

    def resume(self) -> None:
        """Complete a repair an earlier supervisor left half done (the executor's history)."""
        if self.executor is not None:
            report = self.executor.resume()
            if report is not None:
                self.supervisor.phase = Phase.REPAIRING
                self.supervisor.repair_done(self.clock(), report)

    def _start_repair(self, executor: Repairer, plan: RepairPlan) -> None:
        deadline = None if self.repair_deadline is None else self.clock() + self.repair_deadline

        def work() -> None:
            try:
                self._outcome = (executor.execute(plan, deadline=deadline), None)
            except BaseException as error:  # recorded, never fatal to the supervisor
                self._outcome = (None, error)
            self._wake.set()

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
        if self._began is None:
            self._began = now
        changes = self.source.step(now)
        finished = self._poll_repair(now)
        if now - self._looked >= ACKNOWLEDGE_PERIOD and self.executor is not None:
            self._looked = now  # an acknowledgement written by another process (mbd history reset)
            if self.executor.check_acknowledged():
                self._reconsider.set()
        if self._reconsider.is_set():
            self._reconsider.clear()
            sup.reconsider(now)
        observed: Mapping[str, bool | None] = {c.atom: c.value for c in changes}
        if self.probe is not None and not self.probe.fresh(now, within=self.probe.judge_within):
            sup.observe(observed, now)  # kept, never judged: stale pictures are the stack's silence
            self._held = True
            return
        # a silence counted since the last judged step, noticed by this thread or not (a loop that
        # slept through the probe's verdict), or without a probe a plan that failed on the stack:
        # every observer must report again first, then the standing picture is judged again
        silent = self.probe is not None and self.probe.silences != self._silences
        if self._held or silent:
            failed_without_probe = self._held and self.probe is None
            self._held = False
            if self.probe is not None:
                self._silences = self.probe.silences
            if silent or failed_without_probe:
                sup.observe(observed, now)
                sup.hold(now)
                return
        due = sup.next_wakeup()
        if changes or finished or (due is not None and now >= due):
            try:
                plan = sup.update(observed, now)
            except StackError:  # the stack fell silent or busy while a plan was made
                self._held, self._silences = True, -1  # judged again once its observers reported again
                return
            if plan is not None:
                if self.executor is None:
                    sup.repair_done(now, error=RuntimeError("no repair executor"))
                else:
                    self._start_repair(self.executor, plan)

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
                self._notify(now)
                if self._woken_by_source:  # sleep until a change, a deadline or a finished repair
                    due = self.supervisor.next_wakeup()
                    delay = IDLE_WAIT if due is None else min(IDLE_WAIT, max(0.01, due - self.clock()))
                    ping = None if self.notifier is None else self.notifier.next_ping_in(self.clock())
                    if ping is not None:  # systemd's watchdog is pinged from this loop: wake for it
                        delay = min(delay, max(0.01, ping))
                    next_tick = self.clock()
                else:
                    next_tick += self.tick
                    delay = next_tick - self.clock()
                    if delay < 0:
                        next_tick = self.clock()
                        delay = 0.0
                self._wake.wait(delay)
                self._wake.clear()
        finally:
            if self.notifier is not None:
                self.notifier.stopping(f"stopping: {self._reason or 'stopped'}")
            repair = "none"
            if self._worker is not None:
                self._worker.join(self.finish_timeout)
                repair = "abandoned" if self._worker.is_alive() else "finished"
                if repair == "finished":
                    self._poll_repair(self.clock())
            self.supervisor.stop()
            self.log.append(
                Stopped(round(self.supervisor.epoch + self.clock(), 6), reason=self._reason or "stopped", repair=repair)
            )
        return self._reason


def _stack_probe(
    probe: Callable[[], object] | None, log: EventLog, epoch: float, clock: Callable[[], float]
) -> StackProbe | None:
    """The probe asking ``probe()`` (None without a question), its verdicts said in ``log``."""
    if probe is None:
        return None
    from mbd.events import StackBack, StackUnavailable
    from mbd.supervision.reachability import StackProbe

    def said(answering: bool, detail: str, silent: float) -> None:
        at = round(epoch + clock(), 6)
        log.append(StackBack(at, seconds=round(silent, 3)) if answering else StackUnavailable(at, detail=detail))

    return StackProbe(probe, clock=clock, on_change=said)


class _Declared(Protocol):
    """A Zenoh declaration (a subscriber) that can be undone."""

    def undeclare(self) -> None: ...


def _hear_the_stack(session: Any, key: str | None, probe: StackProbe) -> _Declared | None:
    """A subscriber whose every sample on ``key`` is an answer of the stack to ``probe`` (None
    without a key or a session)."""
    if key is None or session is None:
        return None

    def on_sample(sample: object) -> None:
        probe.heard()

    subscriber: _Declared = session.declare_subscriber(key, on_sample)
    return subscriber


def _undeclare(subscriber: _Declared | None) -> None:
    if subscriber is not None:
        try:
            subscriber.undeclare()
        except Exception:  # a session the stack's end already closed
            pass


def run_supervisor(
    model: Model,
    source: ObservationSource,
    control: ProcessControl | None = None,
    *,
    events: EventLog | str | os.PathLike[str] | None = None,
    history: RepairHistory | str | os.PathLike[str] | None = None,
    stable: float | None = None,
    dry_run: bool = False,
    duration: float | None = None,
    session: Any = None,
    tick: float = DEFAULT_TICK,
    clock: Callable[[], float] = time.monotonic,
    stop: threading.Event | None = None,
    model_name: str = "",
    stack: StackIdentity | None = None,
    notifier: Notifier | None = None,
    live_view: str = "",
    probe: Callable[[], object] | None = None,
    probe_heard_on: str | None = None,
) -> EventLog:
    """Supervise ``model``'s system: observations from ``source``, repairs through ``control``.

    ``control`` is a :class:`~mbd.repair.process_control.ProcessControl` (None:
    diagnose and report only); ``history`` a path or a
    :class:`~mbd.repair.history.RepairHistory`; ``stable`` the seed's fixed window in
    seconds (None: adaptive); ``stack`` the :class:`~mbd.repair.stack.StackIdentity`
    supervised (None: the launcher does not say); ``probe`` a cheap question to the stack that
    raises :class:`~mbd.errors.StackUnavailableError` when nobody answers (None: the stack is
    always there), asked by a :class:`~mbd.supervision.reachability.StackProbe`: while it goes
    unanswered nothing is diagnosed; ``probe_heard_on`` a key the stack publishes on by itself
    through the same hub (the launcher's process counts): each of its samples on ``session``
    is an answer, and the probe asks only when they stop.  Runs until ``duration`` passed or ``stop`` is set;
    returns the event log.  ``notifier`` speaks sd_notify to systemd
    (:mod:`mbd.systemd.notify`): ready once every observer reported, the phase and
    the last diagnosis as status, the watchdog pinged by the loop itself.
    """
    from mbd.repair.executor import RepairExecutor
    from mbd.repair.history import RepairHistory
    from mbd.repair.policy import parse_policy

    log = events if isinstance(events, EventLog) else EventLog(events)
    epoch = time.time() - clock()
    if history is not None and not isinstance(history, RepairHistory):
        history = RepairHistory(history)
    assert history is None or isinstance(history, RepairHistory)
    if history is not None and stack is not None:
        history.use_stack(stack.key())  # budgets belong to this life of the stack
    if history is not None and history.on_failure is None:
        from mbd.events import HistoryFailed

        def history_failed(detail: str) -> None:
            risk = (
                (
                    "repairs go on with the history in memory only: a supervisor started after this one dies "
                    "may not know of a repair begun meanwhile, nor of the budgets spent"
                )
                if detail
                else ""
            )
            log.append(HistoryFailed(round(epoch + clock(), 6), detail=detail, risk=risk))

        history.on_failure = history_failed
    executor = None
    managed: Callable[[], frozenset[str]] | None = None
    if control is not None:

        def to_log(event: Event) -> None:
            log.append(event)

        executor = RepairExecutor(control, parse_policy(model), history, clock=clock, on_event=to_log)
        executor.refresh_managed()  # the loop reads the cached set, never the control
        managed = executor.managed
    tester = None
    if session is not None and model.declarations_named("test"):  # active tests over the same session
        from mbd.supervision.active_tests import ZenohTester

        tester = ZenohTester(session)
    supervisor = Supervisor(
        model,
        emit=log.append,
        history=history,
        managed=managed,
        stable=stable,
        settle_times=source.settle_times(),
        dry_run=dry_run,
        epoch=epoch,
        refusal=executor.refusal if executor is not None else None,
        tester=tester,
    )
    stack_probe = _stack_probe(probe, log, epoch, clock)
    loop = SupervisorLoop(
        supervisor,
        source,
        log,
        executor=executor,
        control=control,
        session=session,
        tick=tick,
        clock=clock,
        history=history,
        notifier=notifier,
        live_view=live_view,
        probe=stack_probe,
    )
    log.append(
        Started(
            round(epoch + clock(), 6),
            model=model_name or model.name,
            pid=os.getpid(),
            stable="auto" if stable is None else f"{stable:g}",
            dry_run=dry_run,
            stack=stack.key() if stack is not None else "",
            escalated=loop.escalation(),
            software=tuple(sorted(software_observations(supervisor.diagnoser.theory))),
        )
    )
    if history is not None:  # a recovery closes the history's episode

        def on_recovered(event: Event) -> None:
            if event.KIND is EventKind.RECOVERED:
                if executor is not None:
                    executor.mark_recovered(clock())
                else:
                    history.mark_recovered(clock())

        log.subscribe(on_recovered)
    if stop is not None:
        loop.watch(stop)
    heard = None
    try:
        if stack_probe is not None:
            heard = _hear_the_stack(session, probe_heard_on, stack_probe)
            stack_probe.start()
        loop.resume()
        loop.run(duration)
    finally:
        _undeclare(heard)
        if stack_probe is not None:
            stack_probe.close()
        loop.close()
        if executor is not None:
            executor.close()
    return log
