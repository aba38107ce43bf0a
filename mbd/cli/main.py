"""The ``mbd`` command (docs/contracts.md section 4).

Built-in commands: ``diagnose``, ``compile``, ``validate``, ``repair-plan``,
``supervise`` and ``timeline``.
Other packages add commands through the entry-point group ``mbd.commands``: an
entry point names ``register(subparsers)``, which adds a parser and sets
``handler=run`` with ``run(args) -> int``.  A command whose entry point fails to
load is skipped with a warning logged on ``mbd.cli``, never fatal (the networkx
backend habit).

Exit status: 0 no fault or success, 1 fault diagnosed, 2 bad usage or bad input
(one line on stderr, nothing else printed), 3 no diagnosis, 4 the running system
does not answer (:class:`mbd.errors.StackUnavailableError`, one line on stderr).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from importlib.metadata import entry_points
from typing import Callable, NoReturn, Sequence

from mbd.errors import MbdError

__all__ = ["main", "build_parser", "CommandParser"]

_log = logging.getLogger("mbd.cli")

BUILTIN = (
    "mbd.cli.diagnose", "mbd.cli.compile", "mbd.cli.validate", "mbd.cli.repair_plan", "mbd.cli.security",
    "mbd.cli.supervise", "mbd.cli.timeline",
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


def _load_commands(subparsers: argparse._SubParsersAction) -> list[str]:  # type: ignore[type-arg]
    """Register every command; the commands left out are logged and returned."""
    warnings: list[str] = []

    for module_name in BUILTIN:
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
        try:
            register: Callable[[object], None] = entry.load()
            register(subparsers)
        except Exception as exc:  # a broken plugin never breaks the command
            warnings.append(f"mbd: command plugin {entry.name!r} skipped: {exc}")
            _log.warning("%s", warnings[-1])
    return warnings


def build_parser() -> tuple[CommandParser, list[str]]:
    """The top-level parser with every command registered, and load warnings."""
    parser = CommandParser(
        prog="mbd",
        description="Model-based diagnosis and repair: find the faulty components, plan their restart.",
    )
    parser.add_argument("--version", action="version", version=_version())
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=CommandParser)
    warnings = _load_commands(subparsers)
    return parser, warnings


def _version() -> str:
    from mbd import __version__

    return f"mbd {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (also used by ``python -m mbd``)."""
    parser, warnings = build_parser()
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
