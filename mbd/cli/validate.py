"""``mbd validate MODEL``: check a model file without diagnosing.

Reads and compiles the model, checks its repair policy and launch elements, and
runs every validator registered in the entry-point group ``mbd.validators``
(observer declarations are checked that way by the observers package).
"""

from __future__ import annotations

import argparse
import logging
from importlib.metadata import entry_points

from mbd.cli.common import console
from mbd.models.compiler import compile_model
from mbd.models.reader import load_model
from mbd.repair.policy import parse_policy

__all__ = ["register", "run", "VALIDATORS"]

#: The entry-point group of the validators ``mbd validate`` runs: ``validator(model)``.
VALIDATORS = "mbd.validators"

_log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    parser = subparsers.add_parser("validate", help="check a model file")
    parser.add_argument("model", metavar="MODEL")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    theory = compile_model(model)
    parse_policy(model)  # the <repair> policy and the <launch> descriptions
    for entry in entry_points(group=VALIDATORS):
        try:
            validator = entry.load()
        except Exception as problem:  # a broken plugin is not the model's fault
            _log.warning("validator %r (%s) skipped: %s", entry.name, entry.value, problem)
            continue
        validator(model)  # an MbdError names the file and line
    console().print(
        f"{args.model}: valid - {len(model.components)} components, {len(model.connections)} connections, "
        f"{len(model.dependencies)} dependencies, {len(model.observers)} observers; "
        f"{len(theory.clauses)} clauses, {'Horn' if theory.is_horn() else 'not Horn'}",
        markup=False,
    )
    return 0
