"""``mbd repair-plan MODEL OBS [--history FILE]``: what to restart, and in which order.

Diagnoses the observations (minimum-cardinality diagnoses, as ``mbd
diagnose`` reports by default), then plans the repair with
:func:`mbd.repair.planner.plan_repair` (the seed's Section 6.4; docs/contracts.md
section 4).  ``--history`` names the JSON history of repairs already tried
(:mod:`mbd.repair.history`); a missing file is an empty history.

Only components whose processes the launcher runs (those with a ``<launch>``)
are stopped and started; a hardware component with an ``<action>`` in the
model's ``<repair>`` is repaired by that action (a hung encoder: reset the
encoders); a diagnosis naming anything else (the environment) is a finding.

Exit status: 0 no fault, 1 fault diagnosed (a plan is printed), 2 bad input,
3 no diagnosis within the limits.
"""

from __future__ import annotations

import argparse

from rich.markup import escape

from mbd.cli.common import Subcommands, console, print_json
from mbd.models.observations import load_observations
from mbd.models.reader import load_model
from mbd.ranking.learning import learnt_priors
from mbd.repair.history import RepairHistory
from mbd.repair.planner import RepairPlan, plan_repair
from mbd.repair.policy import parse_policy
from mbd.search.diagnose import Diagnoser, DiagnosisResult

__all__ = ["register", "run", "render_text"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "repair-plan",
        help="plan the restart of the faulty components",
        description="Diagnose, then list the restart sets and the order to stop and start the chosen one.",
    )
    parser.add_argument("model", metavar="MODEL")
    parser.add_argument("observations", metavar="OBS")
    parser.add_argument(
        "--history",
        metavar="FILE",
        default=None,
        help="JSON history of repairs tried; tried restart sets are passed over",
    )
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    history = RepairHistory(args.history) if args.history else None
    diagnoser = Diagnoser(model)
    observations = load_observations(args.observations, diagnoser.theory)
    result = diagnoser.diagnose(observations, validated=True)
    probabilities = None
    if parse_policy(model).choose == "probability" and not result.consistent:
        # <choose by="probability"/>: posteriors under the priors the history teaches
        if history is not None:
            diagnoser.priors = learnt_priors(diagnoser.priors, history.entries)
        diagnoser.rank(result, observations)
        probabilities = result.probabilities
    plan = plan_repair(model, result.diagnoses, history, probabilities=probabilities)
    if args.format == "json":
        print_json(plan.to_json())
    else:
        render_text(result, plan)
    return result.exit_status


def _set(names: tuple[str, ...] | list[str]) -> str:
    return "{" + ", ".join(names) + "}"


def render_text(result: DiagnosisResult, plan: RepairPlan) -> None:
    out = console()
    if result.consistent:
        out.print(f"[bold green]{escape(result.model)}: no fault[/] - nothing to restart.")
        return
    if not result.diagnoses:
        out.print(f"[bold yellow]{escape(result.model)}: no diagnosis[/] - {result.why_none}; no repair planned.")
        return
    out.print(
        f"[bold red]{escape(result.model)}: fault diagnosed[/] - diagnoses "
        + escape(", ".join(_set(d) for d in result.diagnoses))
    )
    for finding in plan.findings:
        out.print(f"finding: {escape(_set(finding))} - nothing to restart or act on; reported")
    if plan.empty:
        out.print("no repair planned.")
        return
    out.print("repair candidates: " + escape(", ".join(_set(c) for c in plan.candidates)))
    note = " (every candidate was tried before: repairing their union)" if plan.all_tried else ""
    out.print(f"chosen: {escape(_set(plan.chosen))}{note}")
    if plan.start_order:
        out.print("stop order:  " + escape(" ".join(plan.stop_order)))
        out.print("start order: " + escape(" ".join(plan.start_order)))
    for action in plan.actions:
        how = f" (query {action.key})" if action.key else ""
        out.print(f"action: {escape(action.action)} {escape(action.component)}{escape(how)}")
