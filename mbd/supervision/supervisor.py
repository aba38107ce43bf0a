"""The supervisor: a state machine from observations to diagnoses, repair plans and findings.

The seed's monitoring algorithm (Section 6.3) with the repair of Section 6.4, as
its experiments run it (Section 6.5): a diagnosis is computed only once the
observations are stable (:mod:`mbd.supervision.window`), because observers need
time to see a fault; during a repair no diagnosis is made, since stopping and
starting services violates observers for a time; after a repair the observers
are given time to report before monitoring resumes.  A repair that did not help
is followed, after the next stable window, by the next candidate the repair
history has not tried (Section 6.4's remark on storing former actions).

A fault is detected when the observations contradict the model (the empty set is
no diagnosis), not merely when an atom is false: hardware predicates such as
``obs_obstacle(l)`` are false in normal operation.  A diagnosis whose plan names
nothing the process control runs (a blocked robot: seed Section 7.4) is a
:class:`~mbd.events.Finding`.

The state machine is pure: no threads, no I/O, the time passed in.
:meth:`Supervisor.update` takes the observations and returns the plan to carry
out, if any; whoever runs the repair (:mod:`mbd.supervision.loop`, with the
:class:`~mbd.repair.executor.RepairExecutor`, which emits the repair's own events)
reports its end with :meth:`Supervisor.repair_done`.  Everything is an event handed to
``emit``; events carry ``epoch + now`` as their Unix time.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, Sequence

from mbd.events import (
    Detection,
    Diagnosis,
    Event,
    Finding,
    NoDiagnosis,
    Observation,
    Plan,
    Recovered,
    Repair,
)
from mbd.health import software_observations
from mbd.models.model import Model
from mbd.repair.planner import RepairPlan, plan_repair
from mbd.search.diagnose import Diagnoser
from mbd.supervision.window import StableWindow

__all__ = ["Phase", "Supervisor", "SEED_SETTLE"]

#: Seconds the seed's fixed-window mode waits after a repair before monitoring again.
SEED_SETTLE = 3.0
#: Seconds a hold after the stack's silence (:meth:`Supervisor.hold`) waits at most, beyond the
#: longest settle time, for the stack's services to come back (their sessions reconnect at their
#: own pace: Zenoh retries a lost link every 1 to 4 s); a picture whole and consistent ends it.
RECONNECT_GRACE = 5.0


def supervising_diagnoser(model: Model) -> Diagnoser:
    """The diagnoser of a long-lived supervisor: LTUR for a Horn theory, else the default choice.

    LTUR (:mod:`mbd.provers.ltur`) follows a supervisor's changing snapshots by their
    differences and is as fast as python-sat on small theories (the measurements in
    :mod:`mbd.provers.select`), and it keeps python-sat's C solvers (7 MB) out of the process.
    """
    from mbd.models.compiler import compile_model

    theory = compile_model(model)
    return Diagnoser(theory, prover="ltur" if theory.is_horn() else "auto")


class Phase(enum.Enum):
    """What the supervisor is doing."""

    MONITORING = "monitoring"  # watching; diagnosing stable inconsistent pictures
    REPAIRING = "repairing"  # a plan is being carried out; no diagnosis
    SETTLING = "settling"  # after a repair: waiting for the restarted components' observers
    STOPPED = "stopped"


Planner = Callable[..., RepairPlan]

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.history import RepairHistory
    from mbd.supervision.active_tests import TestSpec


class FinishedRepair(Protocol):
    """What the supervisor reads of a repair's report (:class:`mbd.repair.executor.RepairReport`)."""

    @property
    def started(self) -> Sequence[str]: ...

    @property
    def restart_set(self) -> Sequence[str]: ...


def _choose_by(model: Model) -> str:
    """The repair policy's ``<choose by>`` (``seed`` when the model has no valid one)."""
    from mbd.errors import MbdError
    from mbd.repair.policy import parse_policy

    try:
        return parse_policy(model).choose
    except MbdError:  # a bad policy is reported by the executor and by mbd validate
        return "seed"


class Supervisor:
    """Diagnosis and repair over a stream of observation pictures (pure state machine).

    ``managed`` are the components the process control runs and may restart
    (a set, or a call that gives it, such as ``RepairExecutor.managed``; None: the
    planner's default); ``stable`` the seed's fixed window in seconds, None for the
    adaptive one over ``settle_times``; ``dry_run`` plans but hands out no plan;
    ``refusal`` says when a diagnosis names components given up on (a spent budget).
    """

    def __init__(
        self,
        model: Model,
        *,
        emit: Callable[[Event], Any] | None = None,
        diagnoser: Diagnoser | None = None,
        history: RepairHistory | None = None,
        managed: frozenset[str] | Callable[[], frozenset[str]] | None = None,
        stable: float | None = None,
        settle_times: Mapping[str, float] | None = None,
        settle_for: float | None = None,
        dry_run: bool = False,
        planner: Planner = plan_repair,
        epoch: float = 0.0,
        refusal: Callable[[Sequence[str]], Event | None] | None = None,
        tester: Callable[[Any], Mapping[str, bool] | None] | None = None,
        robot_phase: Callable[[], str] | None = None,
    ) -> None:
        self.model = model
        #: Asked with the components of a diagnosis that names nothing the planner may restart:
        #: the ``repair-refused`` event when a spent budget is why (``RepairExecutor.refusal``).
        self.refusal = refusal
        self.diagnoser = diagnoser or supervising_diagnoser(model)
        #: Runs a declared active test (:mod:`mbd.supervision.active_tests`) and returns
        #: what it revealed, None when it failed; raises TimeoutError past its max-s.
        self.tester = tester
        self.robot_phase = robot_phase or (lambda: "idle")
        self._tests: tuple[TestSpec, ...] = ()
        if tester is not None:  # the module only for a model with tests (1.7 MB a supervisor keeps)
            from mbd.supervision.active_tests import parse_tests

            self._tests = parse_tests(model, self.diagnoser.theory.index)
        self._test_runs: dict[str, int] = {}
        self.history = history
        self._choose_by = _choose_by(model)
        self._base_priors: dict[str, float] | None = None
        self.managed = managed
        self.window = StableWindow(stable, settle_times)
        self.settle_for = settle_for if settle_for is not None else (SEED_SETTLE if stable is not None else None)
        self.dry_run = dry_run
        self.planner = planner
        self.epoch = epoch
        self._emit_to = emit
        self.events: list[Event] = [] if emit is None else []
        self.phase = Phase.MONITORING
        self._atoms = frozenset(self.diagnoser.theory.index)
        self._software = software_observations(self.diagnoser.theory)
        self._values: dict[str, bool | None] = {}
        self._changed_at: dict[str, float] = {}
        self._snapshot: dict[str, bool] = {}
        self._picture_at: float | None = None
        self._last_good: dict[str, bool] = {}
        self._inconsistent = False
        self._inconsistent_since: float | None = None
        self._failing: frozenset[tuple[str, bool]] = frozenset()
        self._diagnosed = False  # this picture was diagnosed
        self._episode_diagnosed = False  # this inconsistency was diagnosed (settled or whole)
        self._acted = False  # a repair or finding since the last consistent picture
        self._settle_until = 0.0
        self._holding = False  # a hold after the stack's silence (hold())
        self._hold_min = 0.0  # ... that lasts at least until then
        self._hold_waits = False  # ... and has passed that time: it waits for a change or its end
        self._settle_need: frozenset[str] = frozenset()
        self._must_see: frozenset[str] = frozenset()  # to be seen correct before a repair counts as recovered
        self._observed = frozenset(settle_times or ())  # what the observation source observes
        self.plan: RepairPlan | None = None
        self.started_at: float | None = None

    # -- events ------------------------------------------------------------------
    def emit(self, event: Event) -> Event:
        if self._emit_to is None:
            self.events.append(event)
        else:
            self._emit_to(event)
        return event

    def _at(self, now: float) -> float:
        return round(self.epoch + now, 6)

    # -- observations ------------------------------------------------------------
    def observe(self, observations: Mapping[str, bool | None], now: float) -> bool:
        """Take the observations in; True when the diagnosable picture changed."""
        if self.started_at is None:
            self.started_at = now
        values = self._values
        changed = False
        for atom, value in observations.items():
            if values.get(atom, None) is not value or atom not in values:
                if atom in values or value is not None:
                    self.emit(Observation(self._at(now), atom=atom, value=value))
                values[atom] = value
                self._changed_at[atom] = now
                if atom in self._atoms:
                    changed = True
        return changed

    @property
    def values(self) -> Mapping[str, bool | None]:
        """Every observation as last taken (None: unknown)."""
        return self._values

    @property
    def consistent(self) -> bool:
        """Whether the current picture agrees with the model (as of the last change seen
        while monitoring)."""
        return bool(self._snapshot) and not self._inconsistent

    def standing(self, now: float) -> bool:
        """Whether the picture is consistent, or its inconsistency has not yet stood for the stable
        window a diagnosis waits for (:meth:`StableWindow.window`): the health verdict's notion.

        A passing inconsistency (the patrolling robot's drive command ahead of its wheels for a
        few samples) is no more a fault for the verdict than for the diagnosis; one that stands
        that long, or was diagnosed, is."""
        snapshot = self._snapshot
        if not snapshot:
            return False
        if not self._inconsistent:
            return True
        since = self._inconsistent_since
        if since is None or self._episode_diagnosed or self._diagnosed:
            return False
        return now - since < self.window.window(snapshot)

    def snapshot(self) -> dict[str, bool]:
        """The known observations the model has atoms for."""
        return {a: v for a, v in self._values.items() if v is not None and a in self._atoms}

    def next_wakeup(self) -> float | None:
        """The monotonic time at which :meth:`update` must be called even without a change."""
        if self.phase is Phase.SETTLING:
            return self._hold_min if self._holding and not self._hold_waits else self._settle_until
        if self.phase is Phase.MONITORING and self._inconsistent and not self._diagnosed:
            base = self._picture_at if self._picture_at is not None else 0.0
            return base + self.window.window(self._snapshot)
        return None

    # -- the state machine ---------------------------------------------------------
    def update(self, observations: Mapping[str, bool | None], now: float) -> RepairPlan | None:
        """Take the observations at ``now``; the plan to carry out when a repair is due."""
        picture_changed = self.observe(observations, now)
        if self.phase is Phase.REPAIRING or self.phase is Phase.STOPPED:
            return None
        snapshot = self.snapshot()
        if self.phase is Phase.SETTLING:
            if (
                self._acted
                and snapshot
                and self._seen_repaired(snapshot)
                and self.diagnoser.consistent(snapshot, validated=True)
            ):
                self._resume(now)  # recovered before the settle time ran out
            elif self._holding and now >= self._hold_min and self._back(snapshot):
                self._resume(now)  # the stack's services are back: every observation known, consistent
            elif now < self._settle_until:
                if self._holding and now >= self._hold_min:
                    self._hold_waits = True  # for a change, or the grace to end
                return None
            else:
                self._resume(now)
            picture_changed = True
        if picture_changed or self._picture_at is None:
            self._new_picture(snapshot, now)
        if not self._inconsistent:
            return None
        return self._maybe_diagnose(now)

    def _back(self, snapshot: Mapping[str, bool]) -> bool:
        """Every observation the source observes is known again and the picture is consistent."""
        known = all(self._values.get(atom) is not None for atom in self._observed & self._atoms)
        return known and bool(snapshot) and self.diagnoser.consistent(snapshot, validated=True)

    def _resume(self, now: float) -> None:
        self._holding = False
        self.phase = Phase.MONITORING
        self._snapshot = {}
        self._picture_at = None
        self._failing = frozenset()

    def _new_picture(self, snapshot: dict[str, bool], now: float) -> None:
        self._snapshot = snapshot
        self._picture_at = now
        self._diagnosed = False
        consistent = self.diagnoser.consistent(snapshot, validated=True)
        self._inconsistent = not consistent
        if consistent:
            self._last_good = snapshot
            self._failing = frozenset()
            self._inconsistent_since = None
            self._episode_diagnosed = False
            self._test_runs = {}
            if self._acted and snapshot and self._seen_repaired(snapshot):
                self._acted = False
                self._must_see = frozenset()
                self.emit(Recovered(self._at(now)))
            return
        if self._inconsistent_since is None:
            self._inconsistent_since = now
        failing = frozenset(
            (a, v)
            for a, v in snapshot.items()
            if (v is False and a in self._software) or (a in self._last_good and self._last_good[a] != v)
        )
        if failing != self._failing:
            self._failing = failing
            self.emit(Detection(self._at(now), observations=dict(sorted(failing))))

    def _maybe_diagnose(self, now: float) -> RepairPlan | None:
        if self._diagnosed or self._picture_at is None:
            return None
        window = self.window.window(self._snapshot)
        if self.started_at is not None and now - self.started_at < window:
            return None  # the observers have not all had time to report since start-up
        if now - self._picture_at >= window:
            self._diagnosed = True
            self._episode_diagnosed = True
            return self._diagnose(self._snapshot, now)
        if not self.window.adaptive or self._episode_diagnosed or self._inconsistent_since is None:
            return None
        if now - self._inconsistent_since < window:
            return None
        # a persistent inconsistency whose picture keeps changing: diagnose what has settled
        settled = self.window.settled(self._snapshot, self._changed_at, now)
        if not settled or self.diagnoser.consistent(settled, validated=True):
            return None
        self._episode_diagnosed = True
        return self._diagnose(settled, now)

    def _diagnose(self, picture: dict[str, bool], now: float) -> RepairPlan | None:
        result = self.diagnoser.diagnose(picture, validated=True)
        if self._tests and result.size > 1 and not result.consistent:
            picture, result = self._maybe_test(picture, result, now)
        at = self._at(now)
        observations = dict(sorted(picture.items()))
        if result.consistent or not result.diagnoses:
            reason = "consistent" if result.consistent else ("limit" if not result.complete else "contradiction")
            self.emit(NoDiagnosis(at, reason=reason, observations=observations))
            return None
        probabilities = self._rank(result, picture)
        diagnoses = [list(d) for d in result.diagnoses]
        self.emit(
            Diagnosis(
                at,
                diagnoses=diagnoses,
                conflicts=[list(c) for c in result.conflicts],
                observations=observations,
                seconds=float(result.stats.get("seconds", 0.0)),
                probabilities=probabilities or (),
            )
        )
        plan = self._plan(diagnoses, probabilities)
        actions = [{"component": a.component, "action": a.action} for a in plan.actions]
        if plan.empty:  # the planner found nothing to restart or act on: a finding
            self._acted = True
            refused = self.refusal(sorted({c for d in diagnoses for c in d})) if self.refusal is not None else None
            if refused is not None:  # it would have repaired, but a spent budget gave the components up
                self.emit(refused)
            self.emit(
                Finding(
                    at,
                    diagnoses=[list(f) for f in plan.findings] or diagnoses,
                    observations=observations,
                    detail="nothing to repair: a finding for the planner",
                )
            )
            return None
        if plan.findings:
            self.emit(
                Finding(
                    at,
                    diagnoses=[list(f) for f in plan.findings],
                    observations=observations,
                    detail="diagnoses naming nothing repairable, beside the repair",
                )
            )
        self.emit(
            Plan(
                at,
                diagnoses=diagnoses,
                chosen=list(plan.chosen),
                stop_order=list(plan.stop_order),
                start_order=list(plan.start_order),
                actions=actions,
                dry_run=self.dry_run,
            )
        )
        if self.dry_run:
            self._acted = True
            return None
        self.phase = Phase.REPAIRING
        self.plan = plan
        return plan

    def _maybe_test(self, picture: dict[str, bool], result: Any, now: float) -> tuple[dict[str, bool], Any]:
        """Run the declared test that would split the ambiguous ``result`` most, if one is
        allowed in the robot's phase and has runs left in this episode; diagnose again."""
        import time

        from mbd.events import TestDone, TestStarted
        from mbd.ranking.ranked import _checker, _sets
        from mbd.supervision.active_tests import choose_test, test_observations

        self.diagnoser.rank(result, picture, coverage=False)
        probabilities = result.ranking.normalized()
        checker = _checker(self.diagnoser, picture)
        diagnoses = _sets(self.diagnoser, result.diagnoses)
        chosen = choose_test(
            checker, diagnoses, probabilities, picture, self._tests, self.robot_phase(), self._test_runs
        )
        if chosen is None or self.tester is None:
            return picture, result
        spec, expected = chosen
        from mbd.ranking.entropy import entropy

        self._test_runs[spec.name] = self._test_runs.get(spec.name, 0) + 1
        self.emit(
            TestStarted(
                self._at(now),
                test=spec.name,
                reveals=list(spec.reveals),
                diagnoses=[list(d) for d in result.diagnoses],
                probabilities=[round(p, 6) for p in probabilities],
                entropy=round(entropy(probabilities), 6),
                expected_entropy=round(expected, 6),
            )
        )
        started = time.perf_counter()
        revealed: Mapping[str, bool] | None = None
        outcome, detail = "ok", ""
        try:
            revealed = self.tester(spec)
            if revealed is None:
                outcome = "failed"
        except TimeoutError as problem:
            outcome, detail = "timeout", str(problem)
        except Exception as problem:  # a broken test must not stop the repair
            outcome, detail = "failed", f"{type(problem).__name__}: {problem}"
        seconds = time.perf_counter() - started
        if outcome != "ok" or revealed is None:
            self.emit(
                TestDone(self._at(now), test=spec.name, outcome=outcome, seconds=round(seconds, 6), detail=detail)
            )
            return picture, result
        known = {k: bool(v) for k, v in revealed.items() if k in spec.reveals and isinstance(v, bool)}
        after = test_observations(picture, spec, known)
        new_result = self.diagnoser.diagnose(after, validated=True)
        self.emit(
            TestDone(
                self._at(now),
                test=spec.name,
                outcome="ok",
                revealed=known,
                seconds=round(seconds, 6),
                diagnoses=[list(d) for d in new_result.diagnoses],
            )
        )
        if new_result.consistent or not new_result.diagnoses:
            return picture, result  # the test explains nothing: keep the diagnosis it was to split
        return after, new_result

    def _rank(self, result: Any, picture: Mapping[str, bool]) -> list[float] | None:
        """With ``<choose by="probability"/>``: rank ``result`` under the priors learnt from
        the repair history (:mod:`mbd.ranking.learning`) and return the posteriors."""
        if self._choose_by != "probability":
            return None
        from mbd.ranking.learning import learnt_priors

        if self._base_priors is None:
            self._base_priors = dict(self.diagnoser.priors)
        entries = self.history.entries if self.history is not None else ()
        self.diagnoser.priors = learnt_priors(self._base_priors, entries)
        self.diagnoser.rank(result, picture)
        probabilities: list[float] | None = result.probabilities
        return [round(p, 6) for p in probabilities] if probabilities is not None else None

    def _plan(self, diagnoses: Sequence[Sequence[str]], probabilities: Sequence[float] | None = None) -> RepairPlan:
        managed = self.managed() if callable(self.managed) else self.managed
        if probabilities is not None:
            return self.planner(self.model, diagnoses, self.history, managed=managed, probabilities=probabilities)
        return self.planner(self.model, diagnoses, self.history, managed=managed)

    def reconsider(self, now: float) -> None:
        """Diagnose the standing picture again (an operator acknowledged an escalation: what was
        refused or given up on may be repaired now), once its stable window passed from ``now``."""
        if self.phase is Phase.MONITORING and self._inconsistent:
            self._diagnosed = False
            self._episode_diagnosed = False
            self._picture_at = now

    def repair_done(self, now: float, report: FinishedRepair | None = None, error: BaseException | None = None) -> None:
        """The repair handed out by :meth:`update` ended (``report`` or ``error``); settle."""
        if self.phase is not Phase.REPAIRING:
            return
        restarted: Sequence[str] = ()
        if error is not None or report is None:  # the executor reports its own ends; this one it could not
            self.emit(Repair(self._at(now), outcome="error", detail=str(error or "no report"), done_at=self._at(now)))
        else:
            restarted = tuple(report.started)
            repaired = set(restarted) | set(report.restart_set)
            self._must_see = frozenset(self._affected_atoms(repaired))
        self.plan = None
        self._acted = True
        self.phase = Phase.SETTLING
        if self.settle_for is not None:
            self._settle_until = now + self.settle_for
        else:  # adaptive: long enough for every observer of a restarted component to report
            need = [self.window.settle(a) for a in self._atoms_of(restarted)]
            self._settle_until = now + max(need, default=self.window.longest())

    def hold(self, now: float) -> None:
        """The observations were not to be trusted until ``now`` (the stack was silent): judge
        nothing until every observer had time to report again (the longest settle time), and then
        until the picture is whole and consistent (the services are back), for at most
        :data:`RECONNECT_GRACE` seconds more; a fault that stands then is diagnosed as usual."""
        if self.phase in (Phase.MONITORING, Phase.SETTLING):
            self.phase = Phase.SETTLING
            self._holding, self._hold_waits = True, False
            self._hold_min = max(self._hold_min, now + self.window.longest())
            self._settle_until = max(self._settle_until, self._hold_min + RECONNECT_GRACE)
            # what was seen during the silence is no evidence: an output stale because the hub was
            # stopped has not "settled" false, and the inconsistency it made is not one standing
            self._inconsistent_since = None
            for atom in self._changed_at:
                self._changed_at[atom] = max(self._changed_at[atom], now)

    def _affected_atoms(self, components: set[str]) -> list[str]:
        """The software observations of the model about ``components``, seen yet or not: their
        processes and their outputs."""
        atoms: list[str] = []
        for name in sorted(components):
            component = self.model.components.get(name)
            if component is None:
                continue
            names = {f"correct_processes({name})"} | {f"correct({o.connection})" for o in component.outputs}
            atoms += sorted(a for a in names if a in self._software and (a in self._observed or a in self._values))
        return atoms

    def _seen_repaired(self, snapshot: Mapping[str, bool]) -> bool:
        """Every observation the last repair affects was seen, and seen correct: an observation not
        yet seen (a new supervisor's first moments, an observer still waiting) is no recovery."""
        return all(snapshot.get(atom) is True for atom in self._must_see)

    def _atoms_of(self, components: Sequence[str]) -> list[str]:
        """The observed atoms about ``components``: their processes and their outputs."""
        atoms: list[str] = []
        for name in components:
            component = self.model.components.get(name)
            if component is None:
                continue
            names = {f"correct_processes({name})"} | {f"correct({o.connection})" for o in component.outputs}
            atoms += [a for a in self._values if a in names]
        return atoms

    def stop(self) -> None:
        self.phase = Phase.STOPPED
