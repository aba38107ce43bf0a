"""The ``mbd`` command (docs/contracts.md section 4).

Built-in commands: ``diagnose``, ``compile``, ``validate``, ``repair-plan``,
``supervise`` and ``timeline``.
Other packages add commands through the entry-point group ``mbd.commands``: an
entry point, named after the command it adds, names ``register(subparsers)``, which
adds a parser and sets ``handler=run`` with ``run(args) -> int``.  Only the command
the command line names is imported (see :func:`_load_commands`).  A command whose entry point fails to
load is skipped with a warning logged on ``mbd.cli``, never fatal (the networkx
backend habit).

Exit status: 0 no fault or success, 1 fault diagnosed, 2 bad usage or bad input
(one line on stderr, nothing else printed), 3 no diagnosis, 4 the running system
does not answer (:class:`mbd.errors.StackUnavailableError`, one line on stderr).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Callable, NoReturn, Sequence

from mbd.cli.common import Subcommands
from mbd.entry_points import entry_points
from mbd.errors import MbdError
from mbd.lazy import lazy_logger

__all__ = ["main", "build_parser", "CommandParser"]

_log = lazy_logger("mbd.cli")  # logging is imported on the first message

BUILTIN = (
    "mbd.cli.diagnose",
    "mbd.cli.compile",
    "mbd.cli.validate",
    "mbd.cli.repair_plan",
    "mbd.cli.security",
    "mbd.cli.supervise",
    "mbd.cli.timeline",
    "mbd.cli.systemd_units",
    "mbd.cli.history",
    "mbd.cli.analyze",
)


class UsageExit(Exception):
    """Raised by :class:`CommandParser` instead of printing usage and exiting."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (exit 2), not a usage dump."""

    def error(self, message: str) -> NoReturn:
        raise UsageExit(f"{self.prog}: {message}")


def _command_of(module_name: str) -> str:
    return module_name.rsplit(".", 1)[-1].replace("_", "-")


def _load_commands(subparsers: Subcommands, only: str | None = None) -> list[str]:
    """Register every command (or only the command ``only``); those left out are logged and returned.

    ``mbd supervise`` runs for days: it should not hold the modules of every other
    command (the planner's PDDL parser, the certificate tools) in memory, nor wait
    for them at start.  So when the command line names a command, only that one is
    imported; ``mbd --help`` and an unknown name import them all.
    """
    warnings: list[str] = []

    for module_name in BUILTIN:
        if only is not None and _command_of(module_name) != only:
            continue
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            warnings.append(f"mbd: command module {module_name} unavailable: {exc}")
            _log.warning("%s", warnings[-1])
            continue
        module.register(subparsers)
    try:
        found = entry_points(group="mbd.commands")
    except Exception:  # pragma: no cover - broken metadata
        found = ()  # type: ignore[assignment]
    for entry in sorted(found, key=lambda e: e.name):
        if only is not None and entry.name != only:
            continue
        try:
            register: Callable[[object], None] = entry.load()
            register(subparsers)
        except Exception as exc:  # a broken plugin never breaks the command
            warnings.append(f"mbd: command plugin {entry.name!r} skipped: {exc}")
            _log.warning("%s", warnings[-1])
    return warnings


def _named_command(argv: Sequence[str]) -> str | None:
    """The command ``argv`` names, when it names a known one first (else None: load all)."""
    if not argv or argv[0].startswith("-"):
        return None
    name = argv[0]
    if name in {_command_of(m) for m in BUILTIN}:
        return name
    try:
        plugins = {entry.name for entry in entry_points(group="mbd.commands")}
    except Exception:  # pragma: no cover - broken metadata
        return None
    return name if name in plugins else None


def build_parser(argv: Sequence[str] | None = None) -> tuple[CommandParser, list[str]]:
    """The top-level parser and load warnings: with ``argv``, only the command it names."""
    parser = CommandParser(
        prog="mbd",
        description="Model-based diagnosis and repair: find the faulty components, plan their restart.",
    )
    parser.add_argument("--version", action="version", version=_version())
    subparsers: Subcommands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=CommandParser)
    warnings = _load_commands(subparsers, None if argv is None else _named_command(argv))
    return parser, warnings


def _version() -> str:
    from mbd import __version__

    return f"mbd {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (also used by ``python -m mbd``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser, warnings = build_parser(argv)
    try:
        args = parser.parse_args(argv)
    except UsageExit as exc:
        print(exc.message, file=sys.stderr)
        return 2
    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(handler(args))
    except MbdError as exc:
        print(str(exc), file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # pragma: no cover - a bug, not bad input
        if os.environ.get("MBD_DEBUG"):
            raise
        print(f"mbd: internal error: {type(exc).__name__}: {exc} (set MBD_DEBUG=1 for details)", file=sys.stderr)
        return 70


def run() -> NoReturn:
    sys.exit(main())
