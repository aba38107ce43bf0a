"""``mbd robot`` (run the simulated stack in the foreground) and ``mbd inject`` (faults into it).

Registered in the ``mbd.commands`` entry-point group::

    mbd robot [--duration S] [--endpoint E] [--model FILE] [--log-dir DIR] [--security FILE]
    mbd inject KIND [TARGET] [--count N] [--off] [--endpoint E] [--security FILE]

``--listen`` is another name of ``mbd robot --endpoint``.  ``--security FILE``
(else ``$MBD_SECURITY``, else the stack's own credentials) is the security of
:mod:`mbd.security`; ``mbd inject`` presents the ``operator`` identity (the
``supervisor``'s where there is no operator).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from typing import Any

from mbd.errors import UsageError
from mbd.security import add_security_options, use_security_file
from robot.faults import FAULT_KINDS, inject
from robot.launcher.stack import DEFAULT_MODEL, Stack

__all__ = ["register", "register_inject", "run_robot", "run_inject", "SECURITY_HELP"]

SECURITY_HELP = "security file (default $MBD_SECURITY, else the stack's own credentials)"


def register(subparsers: Any) -> None:
    """Add ``mbd robot``."""
    parser = subparsers.add_parser("robot", help="run the simulated robot stack in the foreground")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds (default: until Ctrl-C)")
    parser.add_argument("--endpoint", "--listen", dest="endpoint", default=None,
                        help="Zenoh endpoint to listen on (default tcp/127.0.0.1:7447; off loopback tls/ only)")
    parser.add_argument("--model", default=str(DEFAULT_MODEL), help="model file with <launch> elements")
    parser.add_argument("--log-dir", default=None, help="write each process's output to DIR/COMPONENT.log")
    parser.add_argument("--start-timeout", type=float, default=40.0, metavar="S",
                        help="seconds the whole stack may take to come up (default 40)")
    add_security_options(parser)
    parser.add_argument("--no-simulation", dest="simulation", action="store_false",
                        help="run without the fault-injection queryables")
    parser.set_defaults(handler=run_robot)


def register_inject(subparsers: Any) -> None:
    """Add ``mbd inject``."""
    parser = subparsers.add_parser("inject", help="inject a fault into the running robot stack")
    parser.add_argument("kind", choices=FAULT_KINDS, help="the fault")
    parser.add_argument("target", nargs="?", default="", help="component (MO, CAN, ...) or hardware part (w, m, env)")
    parser.add_argument("--count", type=int, default=2, help="for spawn: the number of processes to run")
    parser.add_argument("--off", action="store_true", help="switch a hardware fault off again")
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack")
    add_security_options(parser)
    parser.set_defaults(handler=run_inject)


def run_robot(args: argparse.Namespace) -> int:
    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration must be positive, not {args.duration}")
    if not args.start_timeout > 0:
        raise UsageError(f"--start-timeout must be positive, not {args.start_timeout}")
    done = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: done.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    use_security_file(args.security, args.allow_plain_remote)
    stack = Stack(args.model, endpoint=args.endpoint, log_dir=args.log_dir, simulation=args.simulation)
    try:
        started = time.monotonic()
        stack.start(timeout=args.start_timeout)
        print(
            f"robot stack up in {time.monotonic() - started:.1f} s on {stack.endpoint} "
            f"(CAN socketcand port {stack.can_port}, stack {stack.identity.stack_id}): {', '.join(stack.order)}",
            flush=True,
        )
        done.wait(args.duration)
        print("stopping the robot stack", flush=True)
    finally:
        stack.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def run_inject(args: argparse.Namespace) -> int:
    use_security_file(args.security, args.allow_plain_remote)
    answer = inject(args.kind, args.target, endpoint=args.endpoint, count=args.count, on=not args.off)
    print(" ".join(f"{k}={v}" for k, v in answer.items()), file=sys.stdout)
    return 0
