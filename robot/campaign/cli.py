"""``mbd campaign``: a seeded fault campaign on the robot stack, or on a user's running stack.

Exit status: 0 when every fault recovered, 1 otherwise, 2 for bad input, 4 when the
stack (or its supervisor) does not answer.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time
from pathlib import Path
from typing import Any

from rich.console import Console

from mbd.cli.common import Subcommands
from mbd.errors import UsageError
from mbd.repair.history import RepairHistory, atomic_write_text
from mbd.robot.campaign.checks import strong_closure
from mbd.robot.campaign.draw import ALL_KINDS, HARDWARE_KINDS, SOFTWARE_KINDS, draw_schedule, fault_count, parse_kinds
from mbd.robot.campaign.report import build_report, print_summary
from mbd.robot.campaign.run import Campaign, lift_budgets
from mbd.robot.launcher.stack import DEFAULT_MODEL
from mbd.security import add_security_options, use_security_file

__all__ = ["register", "run", "hardware_targets"]

#: The component type each hardware fault is injected into (the simulator's names).
HARDWARE_TYPES = {"encoder-hang": "encoder", "blocked": "environment"}


def hardware_targets(model: Any) -> dict[str, str]:
    """The target of each hardware kind in ``model`` (its first component of the kind's type)."""
    found: dict[str, str] = {}
    for kind, ctype in HARDWARE_TYPES.items():
        names = sorted(c.name for c in model.components.values() if c.type == ctype)
        if names:
            found[kind] = names[0]
    return found


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "campaign",
        help="inject a seeded campaign of faults into a stack and judge the supervisor",
        description="Start the robot stack and a separate supervisor (or attach to a running pair with "
        "--connect), inject N seeded faults (alone, two at once, during a repair, and SIGKILLs "
        "of the supervisor) and report what the event log, the history and the process table show.",
    )
    parser.add_argument("--faults", type=int, default=10, metavar="N", help="how many faults to inject (10)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="the schedule's seed (0)")
    parser.add_argument("--report", required=True, metavar="FILE", help="write the report as JSON here")
    parser.add_argument(
        "--kinds",
        default=",".join(ALL_KINDS),
        metavar="K,K",
        help="fault kinds to draw from (default: " + ",".join(ALL_KINDS) + ")",
    )
    parser.add_argument(
        "--model",
        default=None,
        metavar="FILE",
        help="the model (default: the robot stack's); with --connect, the one the running supervisor uses",
    )
    parser.add_argument(
        "--connect",
        default=None,
        metavar="ENDPOINT",
        help="attach to a running stack and supervisor instead of starting them",
    )
    parser.add_argument(
        "--events",
        default=None,
        metavar="FILE",
        help="the supervisor's event log (required with --connect; else kept here)",
    )
    parser.add_argument(
        "--history",
        default=None,
        metavar="FILE",
        help="the supervisor's repair history (required with --connect; else kept here)",
    )
    parser.add_argument("--prefix", default="robot/supervisor", metavar="KEY", help="the supervisor's key prefix")
    parser.add_argument(
        "--fault-timeout",
        type=float,
        default=120.0,
        metavar="S",
        help="seconds each fault may take to be handled and healthy again (120)",
    )
    parser.add_argument(
        "--budgets",
        choices=("lift", "keep"),
        default="lift",
        help="lift the model's restart budgets in a copy (default) or keep them",
    )
    add_security_options(parser)
    parser.set_defaults(handler=run)


def _check(args: argparse.Namespace) -> tuple[Path, tuple[str, ...]]:
    if not 1 <= args.faults <= 10_000:
        raise UsageError(f"--faults must be between 1 and 10000, not {args.faults}")
    if not 0 < args.fault_timeout <= 3600:
        raise UsageError(f"--fault-timeout must be in (0, 3600] seconds, not {args.fault_timeout:g}")
    try:
        kinds = parse_kinds(args.kinds)
    except ValueError as error:
        raise UsageError(str(error)) from None
    for option in ("report", "events", "history"):
        value = getattr(args, option)
        if value is not None and not Path(value).resolve().parent.is_dir():
            raise UsageError(f"cannot write the {option}: folder {Path(value).resolve().parent} does not exist")
    if args.connect is not None:
        missing = [f"--{o}" for o in ("events", "history") if getattr(args, o) is None]
        if missing:
            raise UsageError("--connect needs " + " and ".join(missing) + " (the running supervisor's files)")
        if not Path(args.events).is_file():
            raise UsageError(f"{args.events}: no such event log (the running supervisor's --events file)")
    model = Path(args.model) if args.model is not None else DEFAULT_MODEL
    return model, kinds


def run(args: argparse.Namespace) -> int:
    from mbd.models.reader import load_model

    model_path, kinds = _check(args)
    model = load_model(model_path)
    use_security_file(args.security, args.allow_plain_remote)
    hardware = hardware_targets(model)
    wanted = [k for k in kinds if k in HARDWARE_KINDS and k not in hardware]
    if wanted and args.kinds != ",".join(ALL_KINDS):
        raise UsageError(f"{model_path}: no component of type {HARDWARE_TYPES[wanted[0]]} for fault kind {wanted[0]}")
    kinds = tuple(k for k in kinds if k not in wanted)
    console = Console(highlight=False)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        campaign = Campaign(
            model_path,
            connect=args.connect,
            events=Path(args.events) if args.events else None,
            history=Path(args.history) if args.history else None,
            fault_timeout=args.fault_timeout,
            prefix=args.prefix,
            console=console,
        )
        if args.connect is None and args.budgets == "lift":
            campaign.model_path = lift_budgets(model_path, campaign.dir)
        components = [s.component for s in campaign.specs]
        if any(k in SOFTWARE_KINDS for k in kinds) and not components:
            raise UsageError(f"{model_path}: the model has no <launch> elements: no component to inject faults into")
        closure = strong_closure(model)
        try:
            schedule = draw_schedule(args.faults, args.seed, kinds, components, hardware, closure)
        except ValueError as error:
            raise UsageError(str(error)) from None
        assert fault_count(schedule) == args.faults
        start = time.time()
        with campaign:
            records = campaign.run(schedule, stop.is_set)
            events = [e for e in campaign.tail.events if e.at >= start - 1.0]
            history = [
                h for h in RepairHistory(campaign.history_path).entries if h.wall is None or h.wall >= start - 1.0
            ]
            assert campaign.table is not None
            settings = {
                "seed": args.seed,
                "kinds": list(kinds),
                "budgets": args.budgets if args.connect is None else "the running supervisor's",
                "fault_timeout": args.fault_timeout,
                "model": str(model_path),
                "stack": args.connect or "own",
                "episodes": len(records),
                "scheduled": args.faults,
            }
            report = build_report(records, events, history, campaign.table, closure, start, settings)
        atomic_write_text(Path(args.report), json.dumps(report, indent=2) + "\n")
        print_summary(report, console)
        console.print(f"report written to {args.report}")
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0 if report["recovered"] == report["faults"] == args.faults else 1
