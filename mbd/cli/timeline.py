"""``mbd timeline EVENTS.jsonl -o run.png|svg|pdf|html``: the timing diagram of a recorded run.

Any supervisor event log (a daemon's, a demo's; :mod:`mbd.events`) is
drawn by :func:`mbd.supervision.timeline.draw_timeline`, in the manner of the seed's
Figures 6.5 and 6.6.  Injected faults are not supervisor events; ``--fault
SECONDS:LABEL`` marks one, in seconds since the first event.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mbd.cli.common import Subcommands
from mbd.errors import UsageError
from mbd.events import read_events
from mbd.supervision.timeline import SUFFIXES, draw_timeline

__all__ = ["register", "run", "parse_mark"]


def parse_mark(text: str) -> tuple[float, str]:
    """``8.2:deadlock MO`` as (8.2, "deadlock MO")."""
    at, sep, label = text.partition(":")
    try:
        seconds = float(at)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not SECONDS:LABEL") from None
    if not sep or seconds < 0 or seconds != seconds:
        raise argparse.ArgumentTypeError(f"{text!r} is not SECONDS:LABEL with SECONDS >= 0")
    return seconds, label


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "timeline",
        help="draw the timing diagram of a recorded run's event log",
        description="Draw the timing diagram of a supervisor event log (JSON lines) as PNG, SVG, PDF or HTML.",
    )
    parser.add_argument("events", metavar="EVENTS.jsonl")
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="FILE",
        help="the diagram: .png, .svg, .pdf (matplotlib) or .html (self-contained)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        type=parse_mark,
        default=[],
        metavar="SECONDS:LABEL",
        help="mark an injected fault, in seconds since the first event (repeatable)",
    )
    parser.add_argument(
        "--model",
        default=None,
        metavar="MODEL",
        help="the run's model: its software observations are drawn as such (default: those the log's started event names)",
    )
    parser.add_argument("--title", default="", help="the diagram's title (default: the event file's name)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    output = Path(args.output)
    if output.suffix.lower() not in SUFFIXES:
        raise UsageError(f"-o {args.output!r}: the file name must end in {', '.join(SUFFIXES)}")
    if not output.resolve().parent.is_dir():
        raise UsageError(f"-o {args.output!r}: folder {output.resolve().parent} does not exist")
    events = read_events(args.events)
    if not events:
        raise UsageError("no events to draw", args.events)
    start = min(e.at for e in events)
    faults = [(start + seconds, label) for seconds, label in args.fault]
    software = None
    if args.model is not None:
        from mbd.health import software_observations
        from mbd.models.compiler import compile_model
        from mbd.models.reader import load_model

        software = software_observations(compile_model(load_model(args.model)))
    draw_timeline(
        events, output, faults=faults, start=start, title=args.title or Path(args.events).name, software=software
    )
    return 0
