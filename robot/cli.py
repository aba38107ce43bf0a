"""``mbd robot`` (run the simulated stack in the foreground) and ``mbd inject`` (faults into it).

Registered in the ``mbd.commands`` entry-point group::

    mbd robot [--duration S] [--endpoint E] [--model FILE] [--log-dir DIR] [--security FILE]
              [--namespace NAME] [--link E2 ...]
    mbd inject KIND [TARGET] [--count N] [--off] [--endpoint E] [--security FILE] [--namespace NAME]
    mbd router --listen E [--link E2 ...] [--duration S] [--security FILE]

``--namespace NAME`` puts every key of the stack under ``NAME/`` (docs/fleet.md), and
``--link`` connects the stack's router to other routers (robots, a base station);
``mbd router`` is a base station's router: it routes every robot's keys and runs nothing.

``--listen`` is another name of ``mbd robot --endpoint``.  ``--security FILE``
(else ``$MBD_SECURITY``, else the stack's own credentials) is the security of
:mod:`mbd.security`; ``mbd inject`` presents the ``operator`` identity (the
``supervisor``'s where there is no operator).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time

from mbd.cli.common import Subcommands
from mbd.errors import UsageError
from mbd.namespace import NAMESPACE_ENV, use_namespace
from mbd.robot.faults import FAULT_KINDS, inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.security import add_security_options, use_security_file
from mbd.systemd.notify import Notifier

__all__ = ["register", "register_inject", "register_router", "run_robot", "run_inject", "run_router", "SECURITY_HELP"]

SECURITY_HELP = "security file (default $MBD_SECURITY, else the stack's own credentials)"


def register(subparsers: Subcommands) -> None:
    """Add ``mbd robot``."""
    parser = subparsers.add_parser("robot", help="run the simulated robot stack in the foreground")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds (default: until Ctrl-C)")
    parser.add_argument(
        "--endpoint",
        "--listen",
        dest="endpoint",
        default=None,
        help="Zenoh endpoint to listen on (default tcp/127.0.0.1:7447; off loopback tls/ only)",
    )
    parser.add_argument("--model", default=str(DEFAULT_MODEL), help="model file with <launch> elements")
    parser.add_argument("--log-dir", default=None, help="write each process's output to DIR/COMPONENT.log")
    parser.add_argument(
        "--start-timeout",
        type=float,
        default=40.0,
        metavar="S",
        help="seconds the whole stack may take to come up (default 40)",
    )
    add_security_options(parser)
    parser.add_argument(
        "--no-simulation", dest="simulation", action="store_false", help="run without the fault-injection queryables"
    )
    parser.add_argument("--namespace", default=None, metavar="NAME", help="the robot's name: every key under NAME/")
    parser.add_argument(
        "--link",
        action="append",
        default=[],
        metavar="E2",
        help="another router to connect this stack's router to (repeatable; off loopback tls/)",
    )
    parser.set_defaults(handler=run_robot)


def register_router(subparsers: Subcommands) -> None:
    """Add ``mbd router`` (a base station's router)."""
    parser = subparsers.add_parser("router", help="run a base station's Zenoh router linking robots' routers")
    parser.add_argument(
        "--listen", action="append", required=True, metavar="E", help="endpoint to listen on (repeatable)"
    )
    parser.add_argument(
        "--link", action="append", default=[], metavar="E2", help="another router to connect to (repeatable)"
    )
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds (default: until Ctrl-C)")
    parser.add_argument("--log-dir", default=None, help="write the refusals to DIR/refusals.log")
    parser.add_argument("--security", metavar="FILE", default=None, help=SECURITY_HELP)
    parser.set_defaults(handler=run_router)


def register_inject(subparsers: Subcommands) -> None:
    """Add ``mbd inject``."""
    parser = subparsers.add_parser("inject", help="inject a fault into the running robot stack")
    parser.add_argument("kind", choices=FAULT_KINDS, help="the fault")
    parser.add_argument("target", nargs="?", default="", help="component (MO, CAN, ...) or hardware part (w, m, env)")
    parser.add_argument("--count", type=int, default=2, help="for spawn: the number of processes to run")
    parser.add_argument("--off", action="store_true", help="switch a hardware fault off again")
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack")
    add_security_options(parser)
    parser.add_argument("--namespace", default=None, metavar="NAME", help="the robot to inject into (its namespace)")
    parser.set_defaults(handler=run_inject)


def run_robot(args: argparse.Namespace) -> int:
    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration must be positive, not {args.duration}")
    if not args.start_timeout > 0:
        raise UsageError(f"--start-timeout must be positive, not {args.start_timeout}")
    done = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: done.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    # read (and removed from the environment) before any service starts: no service speaks for the stack
    notifier = Notifier.from_environment()
    use_security_file(args.security, args.allow_plain_remote)
    stack = Stack(
        args.model,
        endpoint=args.endpoint,
        log_dir=args.log_dir,
        simulation=args.simulation,
        namespace=args.namespace,
        link=args.link,
    )
    try:
        started = time.monotonic()
        notifier.status("starting the robot stack")
        stack.start(timeout=args.start_timeout)
        print(
            f"robot stack{' ' + stack.namespace if stack.namespace else ''} up in {time.monotonic() - started:.1f} s"
            f" on {stack.endpoint}{''.join(' linked to ' + e for e in stack.link)} "
            f"(CAN socketcand port {stack.can_port}, stack {stack.identity.stack_id}); started in dependency order: "
            f"{' '.join(stack.order)}",
            flush=True,
        )
        notifier.ready(f"running {len(stack.order)} services on {stack.endpoint}")
        _wait(stack, done, args.duration, notifier)
        if stack.failed.is_set():
            print(f"mbd robot: {stack.failure}", file=sys.stderr, flush=True)
            notifier.stopping(f"stopping: {stack.failure}")
            return 4
        print("stopping the robot stack", flush=True)
        notifier.stopping("stopping the robot stack")
    finally:
        stack.stop()
        notifier.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def _wait(stack: Stack, done: threading.Event, duration: float | None, notifier: Notifier) -> None:
    """Wait for the stop or the duration; ping systemd's watchdog while the stack's hub lives."""
    end = None if duration is None else time.monotonic() + duration
    interval = notifier.watchdog_interval
    turn = 1.0 if interval is None else max(0.05, min(1.0, interval / 4))
    while not done.is_set() and not stack.failed.is_set():
        now = time.monotonic()
        if end is not None and now >= end:
            return
        router = stack.router
        if router is not None and router.process is not None and router.process.poll() is None:
            notifier.keepalive(now)  # a dead hub stops the pings: systemd restarts the stack
        done.wait(turn if end is None else max(0.0, min(turn, end - now)))


def run_router(args: argparse.Namespace) -> int:
    from pathlib import Path

    from mbd.robot.launcher.router import RouterProcess
    from mbd.security import check_endpoint, resolve_security

    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration must be positive, not {args.duration}")
    use_security_file(args.security)
    security = resolve_security()
    for endpoint in args.listen:
        check_endpoint(endpoint, security, "stack", listening=True)
    if args.link and security.tls is None:
        raise UsageError(
            "--link needs TLS (a security file with [tls], see mbd security init): the router "
            "this router connects to is known by its certificate"
        )
    for endpoint in args.link:
        check_endpoint(endpoint, security, "stack")
    done = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: done.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    env = {k: v for k, v in os.environ.items() if k != NAMESPACE_ENV}
    router = RouterProcess(
        args.listen, env, Path(args.log_dir) if args.log_dir else None, link=args.link, base_station=True
    )
    try:
        try:
            router.start()
        except RuntimeError as error:
            raise UsageError(str(error)) from None
        print(f"router on {', '.join(args.listen)}{''.join(' linked to ' + e for e in args.link)}", flush=True)
        done.wait(args.duration)
    finally:
        router.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def run_inject(args: argparse.Namespace) -> int:
    use_security_file(args.security, args.allow_plain_remote)
    use_namespace(args.namespace)
    answer = inject(args.kind, args.target, endpoint=args.endpoint, count=args.count, on=not args.off)
    print(" ".join(f"{k}={v}" for k, v in answer.items()), file=sys.stdout)
    return 0
