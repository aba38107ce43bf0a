"""The planner of the seed's Chapters 4 and 5: PDDL in, plans, kernels, plan invariants, execution.

* :mod:`mbd.robot.planning.reader`: PDDL domains and problems (the ``pddl`` package), checked and grounded
  (``mbd.robot.planning.reader.load_task``; not imported here, so that what only executes plans
  does not load the parser);
* :mod:`mbd.robot.planning.strips`: ground literals, actions and states;
* :mod:`mbd.robot.planning.search`: breadth-first plan search;
* :mod:`mbd.robot.planning.kernels`: computeKernel (Section 4.4);
* :mod:`mbd.robot.planning.plans`: Definitions 1, 3, 4 and 5 as checks;
* :mod:`mbd.robot.planning.conditions`: invariants and preconditions in the rule language, decided by mbd's SAT prover;
* :mod:`mbd.robot.planning.executor`: the extended-plan executor and the loop of the knowledge base Π;
* :mod:`mbd.robot.planning.grounding`: predicates over measured quantities with hysteresis (Section 5.2).
"""

from __future__ import annotations

from mbd.robot.planning.conditions import Condition
from mbd.robot.planning.errors import NoPlanError, PddlError
from mbd.robot.planning.executor import (
    ActionKind,
    ActionSpec,
    Agent,
    Outcome,
    PlanExecution,
    PlanningProblem,
    PlanRecord,
    update_belief,
)
from mbd.robot.planning.kernels import compute_kernels
from mbd.robot.planning.plans import ExtendedPlan, ExtendedProblem, is_feasible, is_feasible_extended
from mbd.robot.planning.search import find_plan, plan_or_none
from mbd.robot.planning.strips import GroundAction, Literal, Task

__all__ = [
    "ActionKind",
    "ActionSpec",
    "Agent",
    "Condition",
    "ExtendedPlan",
    "ExtendedProblem",
    "GroundAction",
    "Literal",
    "NoPlanError",
    "Outcome",
    "PddlError",
    "PlanExecution",
    "PlanRecord",
    "PlanningProblem",
    "Task",
    "compute_kernels",
    "find_plan",
    "is_feasible",
    "is_feasible_extended",
    "plan_or_none",
    "update_belief",
]
