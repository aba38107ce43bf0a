"""The exception hierarchy of mbd.

Every error a user can cause is an :class:`MbdError`.  The command line turns one
into a single line on stderr (``file:line: message``) and its ``exit_status``: 2
for bad input, 4 for :class:`StackUnavailableError` (the system to supervise does
not answer, which is not bad input).
"""

from __future__ import annotations

__all__ = [
    "MbdError",
    "ModelError",
    "RuleSyntaxError",
    "ObservationError",
    "UsageError",
    "RepairError",
    "StackUnavailableError",
    "format_location",
]


def format_location(source: str | None, line: int | None = None, column: int | None = None) -> str:
    """Render ``file:line:column`` with the parts that are known."""
    parts = [source or "<input>"]
    if line is not None:
        parts.append(str(line))
        if column is not None:
            parts.append(str(column))
    return ":".join(parts)


class MbdError(Exception):
    """Root of every error mbd raises for bad input or bad usage.

    ``source`` is the file the problem is in, ``line`` (1-based) and ``column``
    where known.  ``str(error)`` is one line: ``source:line: message``.
    """

    def __init__(
        self,
        message: str,
        source: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.source = source
        self.line = line
        self.column = column

    #: The command line's exit status for this error.
    exit_status: int = 2

    def __str__(self) -> str:
        text = " ".join(self.message.split())  # always one line
        if self.source is None and self.line is None:
            return text
        return f"{format_location(self.source, self.line, self.column)}: {text}"


class ModelError(MbdError):
    """A model file is malformed or describes an impossible system."""


class RuleSyntaxError(ModelError):
    """A rule of the rule language does not parse."""


class ObservationError(MbdError):
    """An observation file is malformed or names atoms the model lacks."""


class UsageError(MbdError):
    """The command line or an API call was used wrongly."""


class RepairError(MbdError):
    """A repair policy or launch description is invalid."""


class StackUnavailableError(MbdError):
    """The stack to supervise does not answer (no router on the endpoint, no launcher):
    exit status 4."""

    exit_status = 4
