"""``mbd supervise MODEL``: the supervisor daemon (seed Sections 6.3-6.5 and 7.4).

A long-running process with its own Zenoh session to the stack (``--connect``,
default ``$MBD_ROBOT_ENDPOINT`` or ``tcp/127.0.0.1:7447``): it runs the model's
observers (found through the entry-point group ``mbd.observation_sources``),
diagnoses once observations are stable, repairs through the launcher's
queryables, publishes findings, and keeps going until SIGTERM/SIGINT or
``--duration``.  With ``--launch`` it starts the model's ``<launch>`` processes
itself and supervises them.  A stack that stops answering once supervised (a stalled
or dead hub or launcher) is waited for, not given up on
(:mod:`mbd.supervision.reachability`).  Exit status: 0 after a stop, 2 bad options or
an unreadable model (one line on stderr), 4 the stack does not answer at start: nothing
listens on the endpoint, it refused our credentials, or nothing arrived on any
observed key within the slowest observer's period plus its grace (one line
naming the endpoint and the keys tried).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence, TextIO

from mbd.cli.common import Subcommands, positive_seconds
from mbd.cli.event_lines import EventLines, describe
from mbd.errors import StackUnavailableError, UsageError
from mbd.events import Event, EventKind, event_to_json
from mbd.security import add_security_options, use_security_file
from mbd.supervision.stop import StopRequest

if TYPE_CHECKING:
    from mbd.events import EventLog
    from mbd.models.model import Model
    from mbd.repair.history import RepairHistory
    from mbd.repair.launch import LaunchSpec
    from mbd.repair.local_process import LocalProcessControl
    from mbd.repair.process_control import ProcessControl
    from mbd.repair.stack import StackIdentity
    from mbd.web.server import LiveView

__all__ = ["register", "run", "default_history", "parse_stable", "describe"]

_TEXT_SKIP = {EventKind.OBSERVATION}


def default_history(model_name: str) -> Path:
    """``$XDG_STATE_HOME/mbd/<model>-history.json`` (``~/.local/state`` when unset)."""
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in model_name) or "model"
    return Path(base) / "mbd" / f"{safe}-history.json"


def parse_stable(text: str) -> float | None:
    """``auto`` (None) or a non-negative number of seconds."""
    if text == "auto":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--stable takes seconds or 'auto', not {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"--stable must be 0 or more seconds, not {text!r}")
    return value


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "supervise",
        help="supervise a running stack: diagnose, repair, report findings",
        description="The supervisor daemon: observe a stack, diagnose stable inconsistencies, repair them.",
    )
    parser.add_argument("model", help="model file (its observers, dependencies, <repair> and <launch>)")
    parser.add_argument(
        "--connect",
        default=None,
        metavar="ENDPOINT",
        help="Zenoh endpoint of the stack's router (default $MBD_ROBOT_ENDPOINT or tcp/127.0.0.1:7447)",
    )
    parser.add_argument(
        "--history",
        default=None,
        metavar="FILE",
        help="repair history (default $XDG_STATE_HOME/mbd/<model>-history.json)",
    )
    parser.add_argument("--events", default=None, metavar="FILE", help="append every event as a JSON line")
    parser.add_argument(
        "--stable",
        type=parse_stable,
        default=None,
        metavar="S|auto",
        help="seconds the observations must be stable before a diagnosis, or auto (default)",
    )
    parser.add_argument("--dry-run", action="store_true", help="diagnose and plan, never act")
    parser.add_argument("--duration", type=positive_seconds, default=None, metavar="S", help="stop after S seconds")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="what is printed")
    parser.add_argument("--launch", action="store_true", help="start the model's <launch> processes and supervise them")
    parser.add_argument(
        "--observers",
        default="monitor",
        metavar="NAME",
        help="observation source (entry point of mbd.observation_sources; default monitor)",
    )
    parser.add_argument(
        "--tick", type=positive_seconds, default=0.05, metavar="S", help="seconds between observer checks"
    )
    parser.add_argument(
        "--prefix",
        default="robot/supervisor",
        metavar="KEY",
        help="Zenoh prefix of events, findings and health (default robot/supervisor)",
    )
    add_security_options(parser)
    parser.add_argument(
        "--launcher",
        default="robot/launcher",
        metavar="KEY",
        help="Zenoh prefix of the stack's launcher (default robot/launcher);"
        " none: no launcher, diagnose and plan but never act (as --dry-run)",
    )
    parser.add_argument(
        "--namespace",
        default=None,
        metavar="NAME",
        help="the robot to supervise: its keys are under NAME/ (mbd robot --namespace)",
    )
    parser.add_argument(
        "--http",
        default=None,
        metavar="HOST:PORT",
        help="serve the live view (read-only page) on HOST:PORT; loopback only, e.g. 127.0.0.1:8080",
    )
    for plugin in _listener_plugins():
        plugin.add_arguments(parser)
    parser.set_defaults(handler=run)


def _listener_plugins() -> list[Any]:
    """The modules of the ``mbd.supervisor_listeners`` entry points: each adds its options
    (``add_arguments(parser)``) and may listen to the events (``start(args, model, log,
    session)`` -> something with ``close()``, or None)."""
    from mbd.entry_points import entry_points  # not importlib.metadata: its email and zipfile stay out

    plugins = []
    for entry in sorted(entry_points(group="mbd.supervisor_listeners"), key=lambda e: e.name):
        try:
            plugins.append(entry.load())
        except ImportError:  # a plugin whose package is not installed adds nothing
            continue
    return plugins


def _printer(out: TextIO, form: str) -> Any:
    lines = EventLines()

    def show(event: Event) -> None:
        if form == "json":
            out.write(event_to_json(event) + "\n")
        elif event.KIND not in _TEXT_SKIP:
            stamp = time.strftime("%H:%M:%S", time.localtime(event.at)) + f".{int(event.at * 1000) % 1000:03d}"
            out.write(f"{stamp} {lines.line(event)}\n")
        out.flush()

    return show


def _say_inherited_escalation(event: Event) -> None:
    """One line on stderr at start when the stack's history leaves it escalated."""
    escalated = getattr(event, "escalated", "")
    if event.KIND is EventKind.STARTED and escalated:
        print(f"mbd supervise: this stack is escalated, repairs are refused: {escalated}", file=sys.stderr, flush=True)


def _writable(path: str, option: str) -> Path:
    target = Path(path)
    folder = target.resolve().parent
    if not folder.is_dir():
        raise UsageError(f"{option} {path}: folder {folder} does not exist")
    if target.is_dir():
        raise UsageError(f"{option} {path}: is a folder")
    return target


def _launcher_probe(session: Any, prefix: str) -> Any:
    """The question that tells the stack answers: the launcher's component list, within 1 s."""
    from mbd.repair.zenoh_control import ZenohProcessControl

    return ZenohProcessControl(session, prefix=prefix, timeout=1.0).components


def _http_address(args: argparse.Namespace) -> tuple[str, int] | None:
    """The live view's address (``--http``), refused before anything starts; None without one."""
    if args.http is None:
        return None
    from mbd.extras import require

    require("aiohttp", "web", "the live view (--http)")
    from mbd.web.server import parse_http_address

    return parse_http_address(args.http)


def _history(args: argparse.Namespace, model_name: str) -> RepairHistory:
    """The repair history (``--history``, else the model's default one, its folder made)."""
    from mbd.repair.history import RepairHistory

    if args.history:
        return RepairHistory(_writable(args.history, "--history"))
    history_path = default_history(model_name)
    try:
        history_path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create {history_path.parent}: {error.strerror}") from None
    return RepairHistory(history_path)


def _start_control(
    args: argparse.Namespace, model: Model, specs: list[LaunchSpec], session: Any
) -> tuple[ProcessControl | None, LocalProcessControl | None, StackIdentity | None, Callable[[], Sequence[str]] | None]:
    """Who restarts: ``(control, local, identity, probe)``.  With ``--launch`` the components
    started here in start order (``local`` owns them); with ``--launcher none`` nobody;
    else the launcher over Zenoh, its stack identity and the question that tells it answers."""
    from mbd.repair.planner import start_order
    from mbd.repair.stack import new_identity, query_identity
    from mbd.supervision.remote import connect_launcher

    if args.launch:
        import dataclasses

        from mbd.repair.local_process import LocalProcessControl

        ours = new_identity()  # this supervisor's launch session is the stack's life
        specs = [dataclasses.replace(spec, env={**spec.env, **ours.environment()}) for spec in specs]
        local = LocalProcessControl(specs)
        for name in start_order(model, [s.component for s in specs]):
            local.start(name)
            local.wait_ready(name, local.spec(name).ready_timeout)
        return local, local, ours, None
    if args.launcher == "none":
        return None, None, None, None  # a system nobody here runs (a discovered one): diagnose and report only
    control = connect_launcher(session, prefix=args.launcher)
    identity = query_identity(session, args.launcher)  # None: a launcher that does not say
    return control, None, identity, _launcher_probe(session, args.launcher)


def _await_stack(source: Any, endpoint: str | None, stop: threading.Event) -> None:
    """Wait until the stack's first observation arrives; nothing at all is StackUnavailableError."""
    waiting = getattr(source, "wait_for_arrival", None)
    if endpoint is not None and callable(waiting):
        silent = waiting(stop)
        if silent is not None and not stop.is_set():
            source.shutdown()
            raise StackUnavailableError(f"{endpoint}: {silent}")


def _start_listeners(
    args: argparse.Namespace,
    model: Model,
    log: EventLog,
    session: Any,
    http: tuple[str, int] | None,
    listeners: list[Any],
) -> LiveView | None:
    """Start the listener plugins (into ``listeners``) and the live view (returned; None without ``--http``)."""
    for plugin in _listener_plugins():
        running = plugin.start(args, model, log, session)
        if running is not None:
            listeners.append(running)
    if http is None:
        return None
    from mbd.web.server import LiveView

    view = LiveView(model, log, *http)
    view.start()
    print(f"live view on {view.url}", file=sys.stderr, flush=True)
    return view


def run(args: argparse.Namespace) -> int:
    from mbd.events import EventLog
    from mbd.models.reader import load_model
    from mbd.namespace import use_namespace
    from mbd.repair.launch import parse_launch_specs
    from mbd.supervision.loop import run_supervisor
    from mbd.supervision.memory import release_free_memory
    from mbd.supervision.remote import DEFAULT_ENDPOINT, open_stack_session
    from mbd.supervision.source import build_source, load_source_factory
    from mbd.systemd.notify import Notifier

    # read (and removed from the environment) before any child is started: the
    # processes the supervisor launches never speak to systemd for it
    notifier = Notifier.from_environment()
    use_security_file(args.security, args.allow_plain_remote)
    use_namespace(args.namespace)  # the observers' sessions, and the supervisor's, speak in it
    http = _http_address(args)
    model = load_model(args.model)
    events_path = _writable(args.events, "--events") if args.events else None
    factory = load_source_factory(args.observers)
    specs = parse_launch_specs(model) if args.launch else []
    if args.launch and not specs:
        raise UsageError("--launch: the model has no <launch> elements", args.model)
    history = _history(args, model.name)
    endpoint = args.connect
    if endpoint is None and not args.launch:
        endpoint = os.environ.get("MBD_ROBOT_ENDPOINT") or DEFAULT_ENDPOINT
    stop = StopRequest()  # set by SIGTERM and SIGINT: safe from a signal handler, tells the loop at once
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    session = None
    local: LocalProcessControl | None = None
    try:
        notifier.status("starting: connecting to the stack" if endpoint is not None else "starting")
        session = open_stack_session(endpoint) if endpoint is not None else None
        control, local, identity, probe = _start_control(args, model, specs, session)
        source = build_source(
            factory, model, session, endpoint=endpoint, tick=args.tick, stack=identity, launcher=args.launcher
        )
        _await_stack(source, endpoint, stop)
        log = EventLog(events_path)
        log.subscribe(_printer(sys.stdout, args.format))
        log.subscribe(_say_inherited_escalation)
        view = None
        listeners: list[Any] = []
        try:
            view = _start_listeners(args, model, log, session, http, listeners)
            release_free_memory()  # what starting up freed, back to the system before the long run
            run_supervisor(
                model,
                source,
                control,
                events=log,
                history=history,
                stable=args.stable,
                dry_run=args.dry_run or control is None,
                duration=args.duration,
                session=session,
                tick=args.tick,
                stop=stop,
                model_name=str(args.model),
                stack=identity,
                notifier=notifier,
                live_view=view.url if view is not None else "",
                probe=probe,
                probe_heard_on=f"{args.launcher}/processes" if probe is not None else None,
            )
        finally:
            for running in listeners:
                running.close()
            if view is not None:
                view.close()
            source.shutdown()
            log.close()
    finally:
        if local is not None:
            local.close()
        if session is not None:
            session.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        notifier.close()
    return 0
