"""``mbd plan DOMAIN PROBLEM [--kernels] [--format text|json]``: a plan, and its kernels.

Registered in the ``mbd.commands`` entry-point group (mbd imports nothing of
robot).  JSON: ``{"plan": ["move(room_c, room_a)", ...]}``, with ``--kernels``
also ``"kernels"``: the n+1 kernels K1..Kn+1 (seed Section 4.4), each a list of
ground literals in the rule language (``"accessible(room_d)"``,
``"not at(room_d)"``).  Exit 0 with a plan, 2 for bad PDDL (one line naming the
file and line), 3 when no plan reaches the goal.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from mbd.cli.common import Subcommands
from mbd.robot.planning.errors import NoPlanError
from mbd.robot.planning.kernels import compute_kernels
from mbd.robot.planning.reader import load_task
from mbd.robot.planning.search import find_plan

__all__ = ["register", "run"]


def register(subparsers: Subcommands) -> None:
    """Add ``mbd plan``."""
    parser = subparsers.add_parser("plan", help="plan for a PDDL domain and problem (and print the kernels)")
    parser.add_argument("domain", metavar="DOMAIN", help="PDDL domain file")
    parser.add_argument("problem", metavar="PROBLEM", help="PDDL problem file")
    parser.add_argument("--kernels", action="store_true", help="also print the kernel of each step (K1..Kn+1)")
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    task = load_task(args.domain, args.problem)
    try:
        plan = find_plan(task)
    except NoPlanError as error:
        print(str(error), file=sys.stderr)
        return 3
    kernels = compute_kernels(task.goal, plan) if args.kernels else None
    if args.format == "json":
        data: dict[str, Any] = {"plan": [a.name for a in plan]}
        if kernels is not None:
            data["kernels"] = [[str(lit) for lit in kernel] for kernel in kernels]
        print(json.dumps(data))
        return 0
    print(f"{task.name}: a plan of {len(plan)} step{'s' if len(plan) != 1 else ''}")
    for i, action in enumerate(plan, 1):
        if kernels is not None:
            print(f"  K{i}: {' and '.join(str(lit) for lit in kernels[i - 1]) or 'true'}")
        print(f"{i:3d}. {action.name}")
    if kernels is not None:
        print(f"  K{len(plan) + 1}: {' and '.join(str(lit) for lit in kernels[-1]) or 'true'}")
    return 0
