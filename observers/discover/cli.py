"""``mbd discover``: watch a live system and write a model of it.

Registered as an ``mbd.commands`` entry point (``discover =
"mbd.observers.discover.cli:register"``); the ``mbd`` command imports nothing of it.
Exit status: 0 a model was written; 2 bad usage (a bad endpoint, an unwritable
``-o``), one line; 4 nothing answers (nothing listens on the endpoint, our credentials
are refused, or the watch saw nothing), one line naming the endpoint.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import threading
import time
from pathlib import Path
from typing import Any

from mbd.cli.common import Subcommands
from mbd.errors import StackUnavailableError, UsageError
from mbd.observers.session import DEFAULT_ENDPOINT, make_config
from mbd.security import add_security_options, use_security_file

__all__ = ["register", "run", "DEFAULT_DURATION"]

#: Seconds a discovery watches when ``--duration`` is not given.
DEFAULT_DURATION = 10.0


def register(subparsers: Subcommands) -> None:
    """Add ``discover`` to the ``mbd`` command's subparsers."""
    parser = subparsers.add_parser(
        "discover",
        help="watch a live Zenoh or ROS 2 system and write a model of it",
        description=(
            "Watch a live system over Zenoh for a while and write a model file of what ran:"
            " components, connections with their measured rates, observers, guessed dependencies."
        ),
    )
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        default=DEFAULT_ENDPOINT,
        help=f"Zenoh endpoint of the system's router or a peer (default {DEFAULT_ENDPOINT})",
    )
    parser.add_argument(
        "--ros2", action="store_true", help="the system is ROS 2 over rmw_zenoh: components are its nodes"
    )
    parser.add_argument(
        "--domain",
        metavar="N",
        type=int,
        default=None,
        help="ROS 2 domain id (with --ros2; default $ROS_DOMAIN_ID, else 0)",
    )
    add_security_options(parser)
    parser.add_argument(
        "--duration",
        metavar="S",
        type=float,
        default=DEFAULT_DURATION,
        help=f"seconds the whole command takes, the watch included (default {DEFAULT_DURATION:g})",
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        default=None,
        help="write the model to FILE (atomically; default: standard output)",
    )
    parser.add_argument(
        "--name",
        metavar="NAME",
        default=None,
        help="the model's name (default: the output file's name, else 'discovered')",
    )
    parser.set_defaults(handler=run)


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*$")


def _output(path: str | None) -> Path | None:
    if path is None:
        return None
    target = Path(path)
    if target.is_dir():
        raise UsageError(f"-o {path}: is a folder")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"-o {path}: no folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise UsageError(f"-o {path}: not writable")
    return target


def _model_name(args: argparse.Namespace, output: Path | None) -> str:
    if args.name is not None:
        if not _NAME.match(args.name):
            raise UsageError(f"--name {args.name!r} is not a model name ([A-Za-z_][A-Za-z0-9_.-]*)")
        return str(args.name)
    if output is not None and _NAME.match(output.stem):
        return output.stem
    return "discovered"


def open_watch_session(endpoint: str) -> Any:
    """A Zenoh client session to ``endpoint`` with the security in force; exit 4 when
    nothing answers there."""
    import zenoh

    from mbd.security.endpoints import parse_endpoint

    try:
        parse_endpoint(endpoint)
        config = make_config(connect=[endpoint])
    except UsageError as refused:
        raise UsageError(f"--connect: {refused}") from None
    config.insert_json5("mode", '"client"')
    try:
        return zenoh.open(config)
    except zenoh.ZError:
        from mbd.security import resolve_security

        hint = "" if resolve_security().none else " (a system without authentication: --security none)"
        raise StackUnavailableError(
            f"mbd discover: nothing answers on {endpoint}: nothing listens there, or it refused our credentials{hint}"
        ) from None
    except Exception as error:  # a malformed endpoint is refused when the session opens
        raise UsageError(f"--connect {endpoint}: {error}") from None


#: Seconds kept, at the end of ``--duration``, for making and writing the model.
FINISH_RESERVE = 0.2


def watch_time(duration: float, now: float | None = None) -> float:
    """How long to watch so that the whole command, from its process's start, takes
    ``duration`` seconds: what start-up (interpreter, imports, session) has left of it
    less :data:`FINISH_RESERVE`, and never less than half of ``duration``."""
    import psutil

    started = psutil.Process().create_time()
    spent = (time.time() if now is None else now) - started
    return max(duration / 2.0, duration - max(0.0, spent) - FINISH_RESERVE)


class _HostScan(threading.Thread):
    """This host's process table, read in the background (:func:`host_processes`)."""

    def __init__(self) -> None:
        super().__init__(name="mbd-discover-hosts", daemon=True)
        self._found: list[Any] = []

    def run(self) -> None:
        from mbd.observers.discover.hosts import host_processes

        try:
            self._found = list(host_processes())
        except Exception:  # no process table to read: nothing is identified
            self._found = []

    def result(self) -> list[Any]:
        self.join()
        return self._found


def _close_soon(session: Any) -> None:
    """Close the session without waiting for it beyond a moment (a close can wait for
    the peer; the watch's results are already taken)."""

    def close() -> None:
        try:
            session.close()
        except Exception:
            pass

    closer = threading.Thread(target=close, name="mbd-discover-close", daemon=True)
    closer.start()
    closer.join(FINISH_RESERVE / 2)


def _domain_of_environment() -> int | None:
    from mbd.observers.ros2.session import domain_in_force

    try:
        return domain_in_force()
    except UsageError:
        return None


def run(args: argparse.Namespace) -> int:
    """Run ``mbd discover``."""
    from mbd.observers.discover.infer import infer
    from mbd.observers.discover.writer import model_text
    from mbd.repair.history import atomic_write_text

    if not args.duration > 0 or args.duration != args.duration:
        raise UsageError(f"--duration {args.duration:g} must be greater than 0")
    if args.domain is not None and not args.ros2:
        raise UsageError("--domain is for ROS 2 systems: give --ros2 too")
    domain: int | None = None
    if args.ros2:
        from mbd.observers.ros2.session import domain_in_force

        domain = domain_in_force(args.domain)
    output = _output(args.output)
    name = _model_name(args, output)
    security = args.security
    if security is None and args.ros2 and not os.environ.get("MBD_SECURITY"):
        security = "none"  # ROS 2 robots run no Zenoh authentication (as the ros2 commands)
    use_security_file(security, args.allow_plain_remote)

    endpoint = str(args.connect)
    if args.ros2:
        from mbd.observers.ros2.session import open_ros2_session

        session = open_ros2_session([endpoint], security=security)  # a peer, as rmw_zenoh's
    else:
        session = open_watch_session(endpoint)
    scan = _HostScan()
    scan.start()  # the process table is read while the watch runs
    watched = watch_time(float(args.duration))
    try:
        if args.ros2:
            from mbd.observers.discover.ros import watch_ros2

            seen, naming = watch_ros2(session, endpoint, watched, int(domain or 0))
        else:
            from mbd.observers.discover.plain import seen_of
            from mbd.observers.discover.watch import watch

            recorded = watch(session, watched)
            if recorded.ros2_tokens:
                print(
                    f"mbd discover: {endpoint} carries a ROS 2 graph ({recorded.ros2_tokens} rmw_zenoh tokens):"
                    " give --ros2 for a model of its nodes and topics",
                    file=sys.stderr,
                )
            seen, naming = seen_of(recorded, endpoint, watched)
    finally:
        _close_soon(session)
    if not seen.participants:
        what = f"no ROS 2 node in domain {domain}" if args.ros2 else "no key and no liveliness token"
        raise StackUnavailableError(f"mbd discover: connected to {endpoint} but saw {what} in {watched:.1f} s")
    found = infer(seen, name=name, naming=naming, processes=scan.result())
    if args.ros2 and args.domain is not None and domain != _domain_of_environment():
        found.ros_domain_attribute = domain  # supervised later, the model keeps the domain it saw
    text = model_text(found)
    if output is None:
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        try:
            atomic_write_text(output, text)
        except OSError as error:
            raise UsageError(f"-o {output}: {error.strerror}") from None
    observed = sum(1 for c in found.connections if c.rate is not None)
    print(
        f"mbd discover: {len(found.components)} components, {len(found.connections)} connections"
        f" ({observed} with a measured rate), {len(found.dependencies)} guessed dependencies"
        + (f" -> {output}" if output is not None else ""),
        file=sys.stderr,
    )
    return 0
