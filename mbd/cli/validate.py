"""``mbd validate MODEL``: check a model file without diagnosing.

Reads and compiles the model, checks its repair policy and launch elements, and
runs every validator registered in the entry-point group ``mbd.validators``
(observer declarations are checked that way by the observers package).
"""

from __future__ import annotations

import argparse
import logging
import sys
from importlib.metadata import entry_points

from mbd.cli.common import Subcommands, console
from mbd.logic.theory import Theory
from mbd.models.compiler import compile_model
from mbd.models.model import Model
from mbd.models.reader import load_model
from mbd.repair.policy import parse_policy

__all__ = ["register", "run", "VALIDATORS", "diagnosability_warnings", "MAX_ANALYZED"]

#: Models with more components than this are not analysed for diagnosability by validate.
MAX_ANALYZED = 200

#: The entry-point group of the validators ``mbd validate`` runs: ``validator(model)``.
VALIDATORS = "mbd.validators"

_log = logging.getLogger(__name__)


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser("validate", help="check a model file")
    parser.add_argument("model", metavar="MODEL")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    theory = compile_model(model)
    parse_policy(model)  # the <repair> policy and the <launch> descriptions
    from mbd.supervision.active_tests import parse_tests

    parse_tests(model, theory.index)  # the <test> declarations
    for entry in entry_points(group=VALIDATORS):
        try:
            validator = entry.load()
        except Exception as problem:  # a broken plugin is not the model's fault
            _log.warning("validator %r (%s) skipped: %s", entry.name, entry.value, problem)
            continue
        validator(model)  # an MbdError names the file and line
    for line in diagnosability_warnings(model, theory):
        print(f"{args.model}: warning: {line}", file=sys.stderr)
    console().print(
        f"{args.model}: valid - {len(model.components)} components, {len(model.connections)} connections, "
        f"{len(model.dependencies)} dependencies, {len(model.observers)} observers; "
        f"{len(theory.clauses)} clauses, {'Horn' if theory.is_horn() else 'not Horn'}",
        markup=False,
    )
    return 0


def diagnosability_warnings(model: Model, theory: Theory) -> list[str]:
    """One line per component that can never be diagnosed alone under the declared
    observers (:mod:`mbd.ranking.diagnosability`): its fault is not detectable, or
    another single fault produces exactly the same observations.  Circuits and models
    with value components or more than :data:`MAX_ANALYZED` components are not analysed."""
    if model.format != "model" or theory.values or len(theory.components) > MAX_ANALYZED:
        return []
    from mbd.ranking.diagnosability import analyze

    lines: list[str] = []
    for report in analyze(model, theory, 1, suggest=False).faults:
        name = report.fault[0]
        if not report.detectable:
            lines.append(
                f"component {name} can never be diagnosed alone: no observation the observers can make shows its fault"
            )
        elif report.indistinguishable_from:
            others = ", ".join(o[0] for o in report.indistinguishable_from)
            lines.append(
                f"component {name} can never be diagnosed alone: "
                f"its fault looks exactly like a fault of {others} to the observers"
            )
    return lines
