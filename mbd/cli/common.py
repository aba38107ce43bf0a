"""Helpers shared by the commands: loading files, printing results."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    from rich.console import Console

__all__ = [
    "Subcommands",
    "console",
    "print_json",
    "positive_float",
    "positive_seconds",
    "non_negative_int",
    "positive_int",
]


#: What a command's ``register(subparsers)`` is given: ``parser.add_subparsers()``.
Subcommands: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"


def console() -> Console:
    """A console on stdout: colour on a terminal, plain text elsewhere (rich, loaded here only:
    a daemon's command never pays for it)."""
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


def positive_seconds(text: str) -> float:
    """A finite, positive number of seconds (an argparse type)."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, not {text!r}")
    return value


def print_json(data: Any) -> None:
    sys.stdout.write(json.dumps(data, sort_keys=False) + "\n")


def positive_float(text: str) -> float:
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value


def non_negative_int(text: str) -> int:
    import argparse

    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 0")
    return int(text)


def positive_int(text: str) -> int:
    import argparse

    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return int(text)
