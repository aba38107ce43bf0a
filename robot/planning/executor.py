"""Executing an extended plan against observations: the seed's Sections 4.2-4.4.

The execution semantics, one tick at a time (a clock and an observation source
are passed in, so it is tested with a fake clock and no robot):

* the belief update ``S ⊕ obs(t) = obs(t) ∪ {l ∈ S | ¬l ∉ obs(t)}`` (eq. 4.1) at
  every tick;
* the invariant checked in parallel with the plan (eqs. 4.6, 4.7): the plan is
  aborted the moment ``inv ∪ S`` is inconsistent (decided by mbd's SAT prover,
  :mod:`mbd.robot.planning.conditions`), whatever action is running;
* before each action ``a_i`` the kernels (Section 4.4): the executor moves to the
  latest ``j >= i`` whose kernel ``K_j`` holds, skipping ``a_i .. a_{j-1}``
  (Fikes, Hart and Nilsson 1981); when ``K_{n+1} = G`` holds the plan has
  succeeded; when no kernel from ``K_i`` on holds it stops for replanning;
* a *discrete* action (eqs. 4.2, 4.3) is done without being executed if its
  effect already holds, started if its precondition holds, else the plan fails;
  once started it lasts its fixed duration, after which its effect joins the
  belief (``exec``: ``eff(a) ∪ {x ∈ S | ¬x ∉ eff(a)}``), unless the actuator
  reports that it could not be executed (**fail**);
* the plan ends as soon as its goal is observed once its first action has
  started (the invariant must hold "until the execution of the plan is
  finished, either by returning the goal state or fail");
* a *durative* action (eqs. 4.4, 4.5) has its precondition checked once, at the
  start, and runs, one loop per tick, until its effect holds in the belief.

:class:`Agent` is the do-forever loop of the knowledge base Π (eq. 4.8): select a
planning problem whose precondition ``C_i`` the belief entails (the first in
order whose goal does not hold yet: a heuristic ``select``), generate a plan
from the belief (:func:`mbd.robot.planning.search.plan_or_none`, or the problem's
pre-coded plan), execute it, and start over, whatever the outcome.
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Protocol, Sequence

from mbd.errors import UsageError
from mbd.logic.formula import And, Atom, Const, Not
from mbd.logic.rules import parse_rule
from mbd.robot.planning.conditions import Condition
from mbd.robot.planning.kernels import compute_kernels, latest_kernel
from mbd.robot.planning.search import plan_or_none
from mbd.robot.planning.strips import GroundAction, Literal, Task

__all__ = [
    "ActionKind",
    "ActionSpec",
    "Actuator",
    "ObservationSource",
    "Outcome",
    "PlanExecution",
    "PlanningProblem",
    "PlanRecord",
    "Agent",
    "update_belief",
    "parse_goal",
]


class ActionKind(enum.Enum):
    """Discrete actions last a fixed, known time; durative ones until their effect is observed."""

    DISCRETE = "discrete"
    DURATIVE = "durative"


@dataclass(frozen=True)
class ActionSpec:
    kind: ActionKind = ActionKind.DURATIVE
    duration: float = 0.0  # seconds, for discrete actions


class Actuator(Protocol):
    """What carries actions out (the behaviour engine)."""

    def start(self, action: GroundAction, now: float) -> None:
        """Begin executing ``action``."""

    def step(self, action: GroundAction, now: float) -> bool:
        """One loop of the running action; False when it cannot be executed (**fail**)."""

    def halt(self, now: float) -> None:
        """Stop whatever runs (the plan ended, was aborted, or failed)."""


class ObservationSource(Protocol):
    """``obs(t)``: the ground literals observed at time ``t`` (atom -> truth value)."""

    def observe(self, now: float) -> Mapping[str, bool]: ...


class Outcome(enum.Enum):
    RUNNING = "running"
    SUCCEEDED = "succeeded"  # the goal holds (Definition 5)
    ABORTED = "aborted"  # inv ∪ S inconsistent (eq. 4.7)
    REPLAN = "replan"  # no kernel from K_i on holds (Section 4.4)
    FAILED = "failed"  # a precondition did not hold, or an action could not be executed


def update_belief(belief: Mapping[str, bool], observation: Mapping[str, bool]) -> dict[str, bool]:
    """``S ⊕ obs(t)`` (eq. 4.1): the observed literals, and those of S they do not negate."""
    merged = dict(belief)
    merged.update(observation)
    return merged


def _true_atoms(belief: Mapping[str, bool]) -> frozenset[str]:
    return frozenset(atom for atom, value in belief.items() if value)


def _holds(literals: Iterable[Literal], belief: Mapping[str, bool]) -> bool:
    return all(bool(belief.get(lit.atom, False)) == lit.positive for lit in literals)


class PlanExecution:
    """One extended plan ``(p, inv)`` being executed: ``[[(p, inv)]](S)`` of eq. 4.6."""

    def __init__(
        self,
        plan: Sequence[GroundAction],
        goal: Sequence[Literal],
        invariant: Condition | None,
        specs: Mapping[str, ActionSpec],
        actuator: Actuator,
        belief: Mapping[str, bool],
        use_kernels: bool = True,
    ) -> None:
        self.plan = tuple(plan)
        self.goal = tuple(goal)
        self.invariant = invariant
        self.specs = specs
        self.actuator = actuator
        self.belief: dict[str, bool] = dict(belief)
        self.kernels = compute_kernels(self.goal, self.plan) if use_kernels else None
        self.index = 0
        self.running = False
        self.started_at = 0.0
        self.outcome = Outcome.RUNNING
        self.reason = ""
        self.skipped: list[str] = []
        self.executed: list[str] = []

    @property
    def current(self) -> GroundAction | None:
        return self.plan[self.index] if self.index < len(self.plan) else None

    def spec(self, action: GroundAction) -> ActionSpec:
        return self.specs.get(action.schema, ActionSpec())

    def _end(self, outcome: Outcome, reason: str, now: float) -> Outcome:
        if self.running or outcome is not Outcome.SUCCEEDED:
            self.actuator.halt(now)
        self.running = False
        self.outcome = outcome
        self.reason = reason
        return outcome

    def tick(self, now: float, observation: Mapping[str, bool]) -> Outcome:
        """Take ``obs(now)``, check the invariant, advance the plan; the outcome so far."""
        if self.outcome is not Outcome.RUNNING:
            return self.outcome
        self.belief = update_belief(self.belief, observation)
        if self.executed and _holds(self.goal, self.belief):
            # "the plan invariant has to be fulfilled until the execution of the plan is
            # finished (either by returning the goal state or fail)": the goal is observed
            return self._end(Outcome.SUCCEEDED, "the goal holds", now)
        if self.invariant is not None and not self.invariant.consistent(self.belief):
            return self._end(Outcome.ABORTED, f"invariant {self.invariant} violated", now)
        while True:
            if self.running:
                action = self.plan[self.index]
                spec = self.spec(action)
                if spec.kind is ActionKind.DURATIVE:
                    if _holds(action.eff, self.belief):  # eq. 4.5: the effect is observed
                        self._finish(action)
                        continue
                    if not self.actuator.step(action, now):
                        return self._end(Outcome.FAILED, f"{action.name} could not be executed", now)
                    return Outcome.RUNNING
                if now - self.started_at >= spec.duration:  # eq. 4.3: exec done
                    self.belief = update_belief(self.belief, {lit.atom: lit.positive for lit in action.eff})
                    self._finish(action)
                    continue
                if not self.actuator.step(action, now):
                    return self._end(Outcome.FAILED, f"{action.name} could not be executed", now)
                return Outcome.RUNNING
            # between actions: kernels, then eq. 4.2 / 4.4 at the start of a_i
            if self.kernels is not None:
                j = latest_kernel(self.kernels, _true_atoms(self.belief), self.index)
                if j is None:
                    kernel = " and ".join(str(lit) for lit in self.kernels[self.index])
                    return self._end(Outcome.REPLAN, f"kernel K{self.index + 1} ({kernel}) does not hold", now)
                if j > self.index:
                    self.skipped.extend(a.name for a in self.plan[self.index : j])
                    self.index = j
            if self.index >= len(self.plan):
                if _holds(self.goal, self.belief):
                    return self._end(Outcome.SUCCEEDED, "the goal holds", now)
                return self._end(Outcome.FAILED, "the plan ended without reaching the goal", now)
            action = self.plan[self.index]
            if _holds(action.eff, self.belief):  # first case of eqs. 4.2 and 4.4
                self.skipped.append(action.name)
                self.index += 1
                continue
            if not _holds(action.pre, self.belief):
                missing = [str(lit) for lit in action.pre if bool(self.belief.get(lit.atom, False)) != lit.positive]
                return self._end(Outcome.FAILED, f"precondition of {action.name} fails: {', '.join(missing)}", now)
            self.actuator.start(action, now)
            self.running = True
            self.started_at = now
            self.executed.append(action.name)
            if self.spec(action).kind is ActionKind.DURATIVE:
                continue  # the first loop of eq. 4.5 runs in this tick
            return Outcome.RUNNING

    def _finish(self, action: GroundAction) -> None:
        self.running = False
        self.index += 1


def parse_goal(text: str) -> tuple[Literal, ...]:
    """A goal in the rule language: a conjunction of literals (``in_reach(ball) and not kicked(ball)``)."""
    formula = parse_rule(text)
    parts = formula.args if isinstance(formula, And) else (formula,)
    literals: list[Literal] = []
    for part in parts:
        if isinstance(part, Atom):
            literals.append(Literal(part.name, True))
        elif isinstance(part, Not) and isinstance(part.arg, Atom):
            literals.append(Literal(part.arg.name, False))
        elif isinstance(part, Const) and part.value:
            continue
        else:
            raise UsageError(f"a goal is a conjunction of literals, not {text!r}")
    return tuple(literals)


@dataclass
class PlanningProblem:
    """One entry ``C_i -> (I, G_i, A, inv_i)`` of the knowledge base Π (eq. 4.8).

    ``plan`` optionally gives a pre-coded plan (action names) instead of a generated one.
    """

    name: str
    goal: str
    precondition: str = "true"
    invariant: str = "true"
    plan: Sequence[str] | None = None
    _goal: tuple[Literal, ...] = field(init=False, repr=False)
    _pre: Condition = field(init=False, repr=False)
    _inv: Condition = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._goal = parse_goal(self.goal)
        self._pre = Condition(self.precondition)
        self._inv = Condition(self.invariant)

    @property
    def goal_literals(self) -> tuple[Literal, ...]:
        return self._goal

    @property
    def precondition_condition(self) -> Condition:
        return self._pre

    @property
    def invariant_condition(self) -> Condition:
        return self._inv


@dataclass(frozen=True)
class PlanRecord:
    """One plan of the loop: what was chosen, when, and how it ended."""

    problem: str
    plan: tuple[str, ...]
    started: float
    ended: float | None = None
    outcome: Outcome = Outcome.RUNNING
    reason: str = ""
    skipped: tuple[str, ...] = ()


class Agent:
    """``[[Π]](I)``: the do-forever loop of Section 4.3, one :meth:`tick` at a time.

    ``history`` keeps the newest ``history_size`` plan records (bounded).
    """

    def __init__(
        self,
        task: Task,
        problems: Sequence[PlanningProblem],
        specs: Mapping[str, ActionSpec],
        actuator: Actuator,
        observations: ObservationSource,
        clock: Callable[[], float],
        use_kernels: bool = True,
        history_size: int = 200,
        on_record: Callable[[PlanRecord], None] | None = None,
    ) -> None:
        self.task = task
        self.problems = list(problems)
        self.specs = specs
        self.actuator = actuator
        self.observations = observations
        self.clock = clock
        self.use_kernels = use_kernels
        self.belief: dict[str, bool] = {atom: True for atom in task.init}
        self.current: PlanExecution | None = None
        self.current_problem: PlanningProblem | None = None
        self.current_started = 0.0
        self.history: deque[PlanRecord] = deque(maxlen=history_size)
        self.on_record = on_record
        self.idle = False

    def generate_plan(self, problem: PlanningProblem) -> list[GroundAction] | None:
        """A plan for ``problem`` from the current belief (its pre-coded plan if it has one)."""
        if problem.plan is not None:
            return [self.task.action(name) for name in problem.plan]
        return plan_or_none(self.task, _true_atoms(self.belief), problem.goal_literals)

    def select(self) -> tuple[PlanningProblem, list[GroundAction]] | None:
        """The first problem whose ``C_i`` holds, whose goal does not hold yet, and that has a plan."""
        for problem in self.problems:
            if not problem.precondition_condition.entailed(self.belief):
                continue
            if problem.plan is None and _holds(problem.goal_literals, self.belief):
                continue
            plan = self.generate_plan(problem)
            if plan is not None:
                return problem, plan
        return None

    def tick(self) -> Outcome | None:
        """One step of the loop; the running plan's outcome, or None when no problem applies."""
        now = self.clock()
        observation = self.observations.observe(now)
        if self.current is None:
            self.belief = update_belief(self.belief, observation)
            chosen = self.select()
            if chosen is None:
                if not self.idle:
                    self.actuator.halt(now)
                self.idle = True
                return None
            self.idle = False
            problem, plan = chosen
            self.current_problem = problem
            self.current_started = now
            self.current = PlanExecution(
                plan,
                problem.goal_literals,
                problem.invariant_condition,
                self.specs,
                self.actuator,
                self.belief,
                self.use_kernels,
            )
            self._record(PlanRecord(problem.name, tuple(a.name for a in plan), now))
        outcome = self.current.tick(now, observation)
        self.belief = self.current.belief
        if outcome is not Outcome.RUNNING:
            assert self.current_problem is not None
            self._record(
                PlanRecord(
                    self.current_problem.name,
                    tuple(a.name for a in self.current.plan),
                    self.current_started,
                    now,
                    outcome,
                    self.current.reason,
                    tuple(self.current.skipped),
                )
            )
            self.current = None
            self.current_problem = None
        return outcome

    def interrupt(self, reason: str) -> None:
        """Stop the running plan from outside (a repair holds the robot); the loop replans later."""
        if self.current is None or self.current_problem is None:
            return
        now = self.clock()
        self.actuator.halt(now)
        self._record(
            PlanRecord(
                self.current_problem.name,
                tuple(a.name for a in self.current.plan),
                self.current_started,
                now,
                Outcome.ABORTED,
                reason,
                tuple(self.current.skipped),
            )
        )
        self.current = None
        self.current_problem = None

    def _record(self, record: PlanRecord) -> None:
        self.history.append(record)
        if self.on_record is not None:
            self.on_record(record)

    def records(self, ended: bool = True) -> list[PlanRecord]:
        return [r for r in self.history if (r.ended is not None) == ended]
