"""``mbd history show|reset [MODEL] [--history FILE]``: the operator's view of a repair history.

``show`` prints the attempts, escalations and acknowledgements of the stack in
force (``--format json`` for scripts); ``reset`` records the operator's
acknowledgement of an escalation (nothing is deleted): a supervisor running on
the stack takes it up within a second, and the next fault is repaired.  The
history is ``--history FILE``, else the default history of ``MODEL``
(``$XDG_STATE_HOME/mbd/<model>-history.json``); the stack in force is
``--stack KEY``, else the stack of the newest entry that names one.  Exit
status: 0, 2 bad options or an unreadable history (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from mbd.cli.common import Subcommands
from mbd.errors import UsageError

__all__ = ["register", "run"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "history",
        help="show a repair history, or acknowledge an escalation",
        description="The repair history of a stack: its attempts, escalations and acknowledgements.",
    )
    parser.add_argument(
        "action", choices=("show", "reset"), help="show: print the stack's record; reset: acknowledge its escalation"
    )
    parser.add_argument(
        "model", nargs="?", default=None, metavar="MODEL", help="model file (its name gives the default history)"
    )
    parser.add_argument(
        "--history",
        default=None,
        metavar="FILE",
        help="repair history (default $XDG_STATE_HOME/mbd/<model>-history.json)",
    )
    parser.add_argument(
        "--stack",
        default=None,
        metavar="KEY",
        help="the stack (id, or namespace/id) whose record it is (default: the newest one named)",
    )
    parser.add_argument("--format", choices=("text", "json"), default="text", help="what show prints")
    parser.add_argument(
        "--by", default="mbd history reset", metavar="TEXT", help="who acknowledges, recorded with the acknowledgement"
    )
    parser.set_defaults(handler=run)


def _history_path(args: argparse.Namespace) -> Path:
    if args.history is not None:
        return Path(args.history)
    if args.model is None:
        raise UsageError("mbd history: give a MODEL or --history FILE")
    from mbd.cli.supervise import default_history
    from mbd.models.reader import load_model

    return default_history(load_model(args.model).name)


def run(args: argparse.Namespace) -> int:
    from mbd.repair.history import RepairHistory
    from mbd.repair.history_view import summary, summary_text

    path = _history_path(args)
    if path.is_dir():
        raise UsageError(f"--history {path}: is a folder")
    if args.action == "reset" and not path.parent.is_dir():
        raise UsageError(f"--history {path}: folder {path.parent} does not exist")
    history = RepairHistory(path)
    history.use_stack(args.stack if args.stack is not None else history.stack_in_force())
    before = summary(history)
    if args.action == "reset":
        history.acknowledge(time.monotonic(), args.by[:200], before["escalated"])
        ended = before["escalated"] or "nothing was escalated"
        print(f"acknowledged for stack {history.stack or '(any)'} in {path}: {ended}", flush=True)
        return 0
    if args.format == "json":
        json.dump(before, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(summary_text(before))
    return 0
