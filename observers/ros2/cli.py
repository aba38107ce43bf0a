"""``mbd ros2``: the ROS 2 graph of a robot on rmw_zenoh, read without ROS installed.

Registered as the ``mbd.commands`` entry point ``ros2``; ``mbd ros2 graph --connect E``
joins the robot's Zenoh router as one more peer and prints its nodes with their
publishers, subscriptions, services and clients.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any, TextIO

from mbd.cli.common import Subcommands
from mbd.errors import StackUnavailableError

__all__ = ["register", "run_graph", "run_lifecycle", "run_wait", "format_graph"]

#: The router when --connect is not given: ``$MBD_ROS2_ROUTER``, else rmw_zenoh's default.
ROUTER_ENV = "MBD_ROS2_ROUTER"
DEFAULT_ROUTER = os.environ.get(ROUTER_ENV) or "tcp/127.0.0.1:7447"


def register(subparsers: Subcommands) -> None:
    """Add ``ros2`` to the ``mbd`` command's subparsers."""
    parser = subparsers.add_parser(
        "ros2",
        help="look at a ROS 2 robot (rmw_zenoh) without ROS installed",
        description="Look at a ROS 2 robot that runs rmw_zenoh, as one more peer of its Zenoh router.",
    )
    commands = parser.add_subparsers(dest="ros2_command", metavar="COMMAND")
    graph = commands.add_parser(
        "graph",
        help="print the nodes, topics and services of the ROS 2 graph",
        description="Read the ROS 2 graph from the @ros2_lv liveliness tokens and print it.",
    )
    add_connection_options(graph)
    graph.add_argument("--format", choices=("text", "json"), default="text")
    graph.add_argument(
        "--timeout",
        metavar="S",
        type=float,
        default=1.0,
        help="seconds to wait for the tokens to answer (default 1)",
    )
    graph.set_defaults(handler=run_graph)
    lifecycle = commands.add_parser(
        "lifecycle",
        help="read or restart a managed (lifecycle) node",
        description="Read a managed node's state, or bring it back to active: deactivate, cleanup,"
        " configure, activate (from whatever state it is in); a repair action of kind command.",
    )
    lifecycle.add_argument("node", metavar="NODE", help="the node's fully qualified name (/ns/name)")
    lifecycle.add_argument("action", choices=("state", "restart"), nargs="?", default="restart")
    add_connection_options(lifecycle)
    lifecycle.add_argument(
        "--timeout", metavar="S", type=float, default=2.0, help="seconds each service call may take (default 2)"
    )
    lifecycle.set_defaults(handler=run_lifecycle)
    wait = commands.add_parser(
        "wait",
        help="wait until a node is in the graph (a launch's ready command)",
        description="Exit 0 once NODE's token is in the ROS 2 graph, 1 when it is not within --timeout.",
    )
    wait.add_argument("node", metavar="NODE", help="the node's fully qualified name (/ns/name)")
    add_connection_options(wait)
    wait.add_argument("--timeout", metavar="S", type=float, default=4.0, help="seconds to wait (default 4)")
    wait.set_defaults(handler=run_wait)
    parser.set_defaults(handler=lambda args: _usage(parser))


def add_connection_options(parser: argparse.ArgumentParser) -> None:
    """``--connect``, ``--domain`` and ``--security`` as every ROS 2 command takes them."""
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        action="append",
        help=f"the robot's Zenoh router (repeatable; default ${ROUTER_ENV}, else tcp/127.0.0.1:7447, rmw_zenoh's)",
    )
    parser.add_argument(
        "--domain", metavar="N", type=int, default=None, help="ROS domain (default $ROS_DOMAIN_ID, else 0)"
    )
    parser.add_argument(
        "--security",
        metavar="none|FILE",
        default="none",
        help="none (default: ROS 2 robots run no Zenoh authentication) or a security file",
    )
    parser.add_argument(
        "--allow-plain-remote",
        action="store_true",
        help="with --security none: allow plain tcp/ to another host (unauthenticated, unencrypted)",
    )


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def format_graph(graph: Any) -> str:
    """The graph as text: one block per node, its entities indented."""
    lines: list[str] = []
    for node in graph.nodes:
        lines.append(node.name)
        for title, endpoints in (
            ("publishes", node.publishers),
            ("subscribes", node.subscriptions),
            ("serves", node.services),
            ("calls", node.clients),
        ):
            for endpoint in endpoints:
                lines.append(f"  {title:<10} {endpoint.name}  [{endpoint.type}]")
    return "\n".join(lines)


def _connect(args: argparse.Namespace, node: str | None = None) -> tuple[Any, int, list[str]]:
    """Check the common options (the node's name, ``--timeout``), then join the robot's router:
    its session, the domain in force and the endpoints tried."""
    from mbd.errors import UsageError
    from mbd.observers.ros2.names import check_ros_name
    from mbd.observers.ros2.session import domain_in_force, open_ros2_session
    from mbd.security import use_security_file

    if node is not None:
        try:
            check_ros_name(node, "node")
        except ValueError as bad:
            raise UsageError(str(bad)) from None
    if args.timeout <= 0:
        raise UsageError(f"--timeout {args.timeout:g} must be greater than 0")
    domain = domain_in_force(args.domain)
    endpoints = args.connect or [DEFAULT_ROUTER]
    use_security_file(args.security, args.allow_plain_remote)
    return open_ros2_session(endpoints, security=args.security), domain, endpoints


def run_graph(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``mbd ros2 graph``: 0 with the graph printed; 4 when nothing answers."""
    from mbd.observers.ros2.graph import read_graph

    out = out if out is not None else sys.stdout
    session, domain, endpoints = _connect(args)
    try:
        graph = read_graph(session, domain, timeout=args.timeout)
    finally:
        session.close()
    if not graph.nodes:
        raise StackUnavailableError(
            f"connected to {', '.join(endpoints)} but no ROS 2 node answered on @ros2_lv/{domain}/**"
            " (another ROS_DOMAIN_ID? is the robot on rmw_zenoh?)"
        )
    if args.format == "json":
        print(json.dumps(graph.as_json(), indent=2), file=out)
    else:
        print(format_graph(graph), file=out)
    return 0


def run_lifecycle(args: argparse.Namespace, out: TextIO | None = None) -> int:
    """``mbd ros2 lifecycle NODE [state|restart]``: 0 done, 1 refused, 4 nothing answers."""
    from mbd.observers.ros2.lifecycle import LifecycleError, get_state, restart_managed
    from mbd.observers.ros2.participant import Participant

    out = out if out is not None else sys.stdout
    session, domain, endpoints = _connect(args, args.node)
    participant = Participant(session, "/mbd_lifecycle", domain=domain)
    try:
        if args.action == "state":
            print(get_state(participant, args.node, args.timeout), file=out)
        else:
            steps = restart_managed(participant, args.node, args.timeout)
            print(f"{args.node} active again: {', '.join(steps)}", file=out)
    except LifecycleError as error:
        print(f"mbd ros2 lifecycle: {error}", file=sys.stderr)
        return 1
    finally:
        participant.close()
        session.close()
    return 0


def run_wait(args: argparse.Namespace) -> int:
    """``mbd ros2 wait NODE``: 0 once the node is in the graph, 1 when not within the timeout."""
    from mbd.observers.ros2.graph import Ros2Graph

    session, domain, _ = _connect(args, args.node)
    graph = Ros2Graph(session, domain)
    try:
        graph.start(min(1.0, args.timeout))
        found = graph.wait_until(lambda g: g.node(args.node) is not None, args.timeout)
    finally:
        graph.close()
        session.close()
    if found is None:
        print(
            f"mbd ros2 wait: {args.node} is not in the graph of domain {domain} after {args.timeout:g} s",
            file=sys.stderr,
        )
        return 1
    return 0
