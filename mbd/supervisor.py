"""The supervisor: watch observations, diagnose once they are stable, repair, settle.

The seed's monitoring algorithm (Section 6.3) with the repair of Section 6.4, as
its experiments run it (Section 6.5): a diagnosis is computed only after the
observations have not changed for a while (five seconds there), because
observers need time to see a fault; during a repair no diagnosis is made,
since stopping and starting services violates observers for a time; after the
repair the observers are given time to settle before monitoring resumes.  A
repair that did not help is followed, after the next stable window, by the
next candidate the repair history has not tried (Section 6.4's remark on
storing former actions).

A fault is detected when the observations contradict the model (the empty
set is no diagnosis), not merely when an atom is false: hardware predicates
such as ``obs_obstacle(l)`` are false in normal operation.  A diagnosis whose
restart set names nothing the process control runs (a blocked robot, an
environment finding) is reported as a finding, not restarted.

The supervisor is driven from outside: :meth:`Supervisor.update` takes the
current observations (true or false per atom; unknown ones left out) and the
time from a monotonic clock, so it is tested with a fake clock.  It owns the
one worker thread that runs a repair, and joins it on :meth:`close`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from mbd.models.model import Model
from mbd.search.diagnose import Diagnoser, DiagnosisResult

__all__ = ["Supervisor", "SupervisorEvent", "MONITORING", "REPAIRING", "SETTLING"]

MONITORING, REPAIRING, SETTLING = "monitoring", "repairing", "settling"


@dataclass(frozen=True)
class SupervisorEvent:
    """One thing the supervisor saw, concluded or did.

    ``kind`` is ``detection`` (the observations turned inconsistent with the model, or
    changed while inconsistent; ``data["observations"]`` holds the false observer atoms
    and the atoms that changed since the last consistent picture), ``diagnosis``
    (``diagnoses``, ``seconds``), ``no-diagnosis``, ``plan`` (the repair plan),
    ``finding`` (a diagnosis with nothing to restart), ``repair`` (``stopped``,
    ``started``, ``outcome``, ``done_at``), ``recovered`` (consistent again after a
    repair).
    """

    kind: str
    at: float
    data: dict[str, Any] = field(default_factory=dict)


class Supervisor:
    """Diagnosis and repair over a stream of observation snapshots."""

    def __init__(
        self,
        model: Model,
        executor: Any = None,
        *,
        diagnoser: Diagnoser | None = None,
        history: Any = None,
        clock: Callable[[], float] = time.monotonic,
        stable_for: float = 5.0,
        settle_for: float = 3.0,
        on_event: Callable[[SupervisorEvent], None] | None = None,
        threaded: bool = True,
    ) -> None:
        self.model = model
        self.diagnoser = diagnoser or Diagnoser(model)
        self.executor = executor
        self.history = history
        self.clock = clock
        self.stable_for = stable_for
        self.settle_for = settle_for
        self.on_event = on_event
        self.threaded = threaded
        self.phase = MONITORING
        self.events: list[SupervisorEvent] = []
        self._snapshot: dict[str, bool] = {}
        self._last_good: dict[str, bool] = {}
        self._inconsistent = False
        self._failing: frozenset[tuple[str, bool]] = frozenset()
        self._changed_at: float | None = None
        self._diagnosed = False
        self._repaired_since_healthy = False
        self._settle_until = 0.0
        self._worker: threading.Thread | None = None
        self._report: Any = None
        self._error: BaseException | None = None
        self._atoms = set(self.diagnoser.theory.index)

    # -- events ----------------------------------------------------------------------
    def _emit(self, kind: str, at: float, **data: Any) -> SupervisorEvent:
        event = SupervisorEvent(kind, at, data)
        self.events.append(event)
        if self.on_event is not None:
            try:
                self.on_event(event)
            except Exception:  # a broken listener never stops the supervisor
                pass
        return event

    # -- the loop ----------------------------------------------------------------------
    def update(self, observations: Mapping[str, bool | None], now: float | None = None) -> None:
        """Take the current observations; diagnose and repair when it is time."""
        now = self.clock() if now is None else now
        snapshot = {a: v for a, v in observations.items() if v is not None and a in self._atoms}
        if self.phase == REPAIRING:
            self._poll_repair(now)
            return
        if self.phase == SETTLING:
            if now < self._settle_until:
                return
            self.phase = MONITORING
            self._snapshot = {}
            self._changed_at = None
        if snapshot != self._snapshot or self._changed_at is None:
            self._snapshot = snapshot
            self._changed_at = now
            self._diagnosed = False
            self._inconsistent = not self.diagnoser.consistent(snapshot, validated=True)
            if not self._inconsistent:
                self._last_good = snapshot
                self._failing = frozenset()
            else:
                failing = frozenset(
                    (a, v) for a, v in snapshot.items()
                    if (v is False and a.startswith("correct")) or (a in self._last_good and self._last_good[a] != v)
                )
                if failing != self._failing:
                    self._failing = failing
                    self._emit("detection", now, observations=dict(sorted(failing)))
        if not self._inconsistent:
            if self._repaired_since_healthy and snapshot:
                self._repaired_since_healthy = False
                self._emit("recovered", now)
                if self.history is not None and hasattr(self.history, "mark_recovered"):
                    self.history.mark_recovered(now)
            return
        if self._diagnosed or now - self._changed_at < self.stable_for:
            return
        self._diagnosed = True
        self._diagnose_and_repair(snapshot, now)

    def _diagnose_and_repair(self, snapshot: dict[str, bool], now: float) -> None:
        result: DiagnosisResult = self.diagnoser.diagnose(snapshot, validated=True)
        if not result.diagnoses or result.consistent:
            self._emit("no-diagnosis", now, consistent=result.consistent, complete=result.complete)
            return
        self._emit("diagnosis", now, diagnoses=result.diagnoses, conflicts=result.conflicts,
                   seconds=result.stats.get("seconds", 0.0))
        if self.executor is None:
            return
        from mbd.repair.planner import plan_repair

        plan = plan_repair(self.model, result.diagnoses, self.history)
        control = getattr(self.executor, "control", None)
        managed = set(control.components()) if control is not None else None
        if managed is not None and not managed & set(plan.chosen):
            self._emit("finding", now, diagnoses=result.diagnoses, detail="nothing to restart")
            return
        self._emit("plan", now, chosen=list(plan.chosen), stop_order=list(plan.stop_order),
                   start_order=list(plan.start_order))
        self.phase = REPAIRING
        self._report = None
        self._error = None
        if self.threaded:
            self._worker = threading.Thread(target=self._run_repair, args=(plan,), name="mbd-repair", daemon=True)
            self._worker.start()
        else:
            self._run_repair(plan)
            self._poll_repair(now)

    def _run_repair(self, plan: Any) -> None:
        try:
            self._report = self.executor.execute(plan)
        except BaseException as exc:  # reported, never fatal to the supervisor
            self._error = exc

    def _poll_repair(self, now: float) -> None:
        if self._worker is not None and self._worker.is_alive():
            return
        self._worker = None
        report = self._report
        if self._error is not None:
            self._emit("repair", now, outcome="error", detail=str(self._error), stopped=[], started=[], done_at=now)
        elif report is not None:
            self._emit("repair", now, outcome=report.outcome, stopped=list(report.stopped),
                       started=list(report.started), failed=list(report.failed), done_at=report.done_at,
                       started_at=report.started_at)
        self._repaired_since_healthy = True
        self.phase = SETTLING
        self._settle_until = now + self.settle_for

    def close(self, timeout: float = 60.0) -> None:
        """Wait for a running repair to end (the supervisor owns its worker)."""
        if self._worker is not None:
            self._worker.join(timeout)
