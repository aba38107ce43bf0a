"""``mbd observe``: run a model's observers against a live system, print each change.

Registered as an ``mbd.commands`` entry point (``observe = "mbd.observers.cli:register"``),
so the ``mbd`` command finds it without importing this package.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any, TextIO

from mbd.cli.common import Subcommands
from mbd.errors import StackUnavailableError, UsageError
from mbd.namespace import use_namespace
from mbd.observers.monitor import DEFAULT_TICK, Change, Monitor
from mbd.observers.session import DEFAULT_ENDPOINT, make_config, open_session
from mbd.security import add_security_options, resolve_security, use_security_file
from mbd.security.reach import check_linked

__all__ = ["register", "run", "format_change"]


def register(subparsers: Subcommands) -> None:
    """Add ``observe`` to the ``mbd`` command's subparsers."""
    parser = subparsers.add_parser(
        "observe",
        help="run the model's observers against a live system and print each change",
        description=(
            "Run the <observer> elements of MODEL against a live system over Zenoh"
            " (loopback, multicast scouting off) and print each change of an observation."
        ),
    )
    parser.add_argument("model", metavar="MODEL", help="the model file")
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        action="append",
        help=f"Zenoh endpoint to connect to (repeatable; default {DEFAULT_ENDPOINT})",
    )
    parser.add_argument("--duration", metavar="S", type=float, default=None, help="stop after S seconds")
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.add_argument(
        "--namespace",
        default=None,
        metavar="NAME",
        help="the robot to observe: its keys are under NAME/ (mbd robot --namespace)",
    )
    parser.add_argument(
        "--process-status",
        metavar="KEY",
        default=None,
        help="read process counts from the status published on KEY (a stack on another host:"
        " robot/launcher/processes) instead of this host's process table",
    )
    add_security_options(parser)
    parser.add_argument(
        "--tick-ms",
        metavar="MS",
        type=float,
        default=DEFAULT_TICK * 1000,
        help=f"evaluate the observers every MS milliseconds (default {DEFAULT_TICK * 1000:g})",
    )
    parser.set_defaults(handler=run)


def format_change(change: Change, form: str) -> str:
    """One output line for a change."""
    if form == "json":
        return json.dumps(change.as_json())
    value = {True: "true", False: "false", None: "unknown"}[change.value]
    return f"{change.at:8.3f}  {change.atom}  {value}"


def _load_model(path: str) -> Any:
    try:
        from mbd.models.reader import load_model
    except ImportError:  # the engine's reader not installed: nothing to observe with
        raise UsageError("this mbd has no model reader (mbd.models.reader)", source=path) from None
    return load_model(path)


def run(args: argparse.Namespace, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Run ``mbd observe``: 0 when the observations agree with the model at the end, 1 when not.

    A false hardware predicate (``obs_obstacle(l)`` with nothing in front) is no fault;
    what counts is a false ``correct(...)``/``correct_processes(...)`` observation or
    observations that contradict the model.  When the session links to no endpoint,
    or nothing arrives on any observed key within the slowest observer's period plus
    its grace, :class:`StackUnavailableError` (exit 4) says why in one line.
    """
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    if args.duration is not None and args.duration < 0:
        raise UsageError(f"--duration {args.duration:g} is negative")
    if args.tick_ms <= 0:
        raise UsageError(f"--tick-ms {args.tick_ms:g} must be greater than 0")
    endpoints = args.connect or [DEFAULT_ENDPOINT]
    use_security_file(args.security, args.allow_plain_remote)
    use_namespace(args.namespace)
    try:
        make_config(connect=endpoints)
    except UsageError as refused:
        raise UsageError(f"--connect: {refused}") from None
    model = _load_model(args.model)
    if args.process_status:
        model = _with_process_status(model, args.process_status)
    monitor = Monitor(model, tick=args.tick_ms / 1000.0)

    def on_change(change: Change) -> None:
        print(format_change(change, args.format), file=out, flush=True)

    def on_problem(problem: str) -> None:
        print(f"mbd observe: {problem}", file=err, flush=True)

    for message in monitor.new_problems():
        on_problem(message)
    if not monitor.observers:
        on_problem(f"{args.model}: the model declares no observers")
    session: Any = None
    stop = threading.Event()
    try:
        if any(o.needs_session() for o in monitor.observers):  # probes of HTTP, TCP, commands need none
            session = open_session(connect=endpoints)
            check_linked(session, endpoints, resolve_security())
        monitor.setup(session)
        started = time.monotonic()
        try:
            deadline = monitor.arrival_deadline()
            if deadline is not None:
                first = max(0.0, deadline - monitor.clock())
                if args.duration is not None:
                    first = min(first, args.duration)
                monitor.run(first, on_change, on_problem, stop)
                silent = monitor.silence()
                if silent is not None and not stop.is_set():
                    raise StackUnavailableError(f"{', '.join(endpoints)}: {silent}")
            left = None if args.duration is None else max(0.0, args.duration - (time.monotonic() - started))
            if left is None or left > 0:
                monitor.run(left, on_change, on_problem, stop)
        except KeyboardInterrupt:
            stop.set()
    finally:
        monitor.shutdown()
        if session is not None:
            try:
                session.close()
            except Exception:
                pass
    for message in monitor.new_problems():
        on_problem(message)
    return 0 if _agrees(model, monitor.known()) else 1


def _with_process_status(model: Any, key: str) -> Any:
    """``model`` whose ``processes`` observers read the counts published on ``key``."""
    import dataclasses

    observers = [
        dataclasses.replace(d, attributes={**d.attributes, "status-key": key})
        if d.attributes.get("kind") == "processes"
        else d
        for d in model.observers
    ]
    return dataclasses.replace(model, observers=observers)


def _agrees(model: Any, observations: dict[str, bool]) -> bool:
    """The system is healthy (:func:`mbd.health.healthy`)."""
    from mbd.health import healthy
    from mbd.search.diagnose import Diagnoser

    return healthy(Diagnoser(model), observations)
