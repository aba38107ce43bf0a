"""``mbd fleet``: every robot's health, phase, diagnoses, repairs and findings, live.

Registered in the ``mbd.commands`` entry-point group::

    mbd fleet --connect E [--duration S] [--http 127.0.0.1:PORT] [--format text|json] [--stale S]

It connects to one router of the fleet (a base station's, or any robot's: the
routers are linked) and prints one line per change of a robot's record: with
``--format json`` one JSON object a line with ``robot`` (the namespace),
``health`` (``healthy``, ``unhealthy``, ``unknown``), ``phase``, ``at`` (Unix
seconds), ``reason``, ``diagnosis``, ``repairs``, ``last_repair``, ``findings``,
``live`` and ``live_view``.  ``--http`` serves the fleet page as well.  Exit
status: 0 after ``--duration`` or a stop, 2 bad options, 4 no router answers.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from typing import Any, TextIO

from mbd.cli.common import Subcommands, positive_seconds
from mbd.fleet.state import DEFAULT_STALE, RobotView

__all__ = ["register", "run", "describe"]


def register(subparsers: Subcommands) -> None:
    """Add ``mbd fleet``."""
    parser = subparsers.add_parser(
        "fleet",
        help="watch every robot's supervisor on a Zenoh network",
        description="Every robot's health, phase, diagnoses, repairs and findings, live.",
    )
    parser.add_argument("--connect", required=True, metavar="ENDPOINT", help="Zenoh endpoint of a router of the fleet")
    parser.add_argument("--duration", type=positive_seconds, default=None, metavar="S", help="stop after S seconds")
    parser.add_argument("--http", default=None, metavar="HOST:PORT", help="serve the fleet page (loopback only)")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="what is printed")
    parser.add_argument(
        "--stale",
        type=positive_seconds,
        default=DEFAULT_STALE,
        metavar="S",
        help=f"seconds without a status after which a robot is unknown (default {DEFAULT_STALE:g})",
    )
    parser.add_argument(
        "--security",
        default=None,
        metavar="FILE",
        help="security file (default $MBD_SECURITY, else the stack's own credentials)",
    )
    parser.set_defaults(handler=run)


def describe(view: RobotView, at: float) -> str:
    """One line of text for a robot's record."""
    stamp = time.strftime("%H:%M:%S", time.localtime(at)) + f".{int(at * 1000) % 1000:03d}"
    parts = [f"{stamp} {view.robot} {view.health}"]
    if view.phase:
        parts.append(view.phase)
    if view.reason:
        parts.append(f"({view.reason})")
    if view.diagnosis:
        parts.append("diagnosis " + " or ".join("{" + ", ".join(d) + "}" for d in view.diagnosis))
    if view.repairs:
        parts.append(f"repairs {view.repairs} (last {view.last_repair})")
    if view.findings:
        parts.append("finding " + " or ".join("{" + ", ".join(d) + "}" for d in view.findings[-1]))
    if view.live_view:
        parts.append(view.live_view)
    return " ".join(parts)


def _printer(out: TextIO, form: str) -> Any:
    lock = threading.Lock()

    def show(view: RobotView, at: float) -> None:
        line = json.dumps(view.to_json(at)) if form == "json" else describe(view, at)
        with lock:
            out.write(line + "\n")
            out.flush()

    return show


def run(args: argparse.Namespace) -> int:
    from mbd.fleet.watch import FleetWatch, open_fleet_session
    from mbd.security import use_security_file

    use_security_file(args.security)
    http = None
    if args.http is not None:
        from mbd.extras import require

        require("aiohttp", "web", "the fleet page (--http)")
        from mbd.web.server import parse_http_address

        http = parse_http_address(args.http)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    session = open_fleet_session(args.connect)
    watch = FleetWatch(session, stale=args.stale)
    page = None
    try:
        watch.subscribe(_printer(sys.stdout, args.format))
        if http is not None:
            from mbd.fleet.server import FleetPage

            page = FleetPage(watch, *http)
            page.start()
            print(f"fleet page on {page.url}", file=sys.stderr, flush=True)
        watch.start()
        stop.wait(args.duration)
    finally:
        watch.close()
        if page is not None:
            page.close()
        session.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
