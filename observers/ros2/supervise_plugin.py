"""``mbd supervise ... --ros2-diagnostics [--ros2-domain N]``: the verdict on ``/diagnostics``.

A supervisor listener plugin (the ``mbd.supervisor_listeners`` entry point ``ros2``): mbd
asks it for its options and, once the event log exists, to start; this module imports
nothing heavy until then.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_arguments", "start"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ros2-diagnostics",
        action="store_true",
        help="publish each component's status on the ROS 2 topic /diagnostics (rmw_zenoh) through --connect",
    )
    parser.add_argument(
        "--ros2-domain",
        type=int,
        default=None,
        metavar="N",
        help="ROS domain of /diagnostics (default $ROS_DOMAIN_ID, else 0)",
    )


def start(args: argparse.Namespace, model: Any, log: Any, session: Any) -> Any:
    """The reporter subscribed to ``log``, or None when not asked for."""
    if not getattr(args, "ros2_diagnostics", False):
        return None
    from mbd.errors import UsageError

    if session is None:
        raise UsageError("--ros2-diagnostics needs --connect (the ROS 2 robot's Zenoh router)")
    from mbd.observers.ros2.diagnostics import DiagnosticsReporter
    from mbd.observers.ros2.session import domain_in_force

    reporter = DiagnosticsReporter(model, session, domain=domain_in_force(args.ros2_domain))
    unsubscribe = log.subscribe(reporter)

    class _Running:
        def close(self) -> None:
            unsubscribe()
            reporter.close()

    return _Running()
