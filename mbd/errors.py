"""The exception hierarchy of mbd.

Every error a user can cause is an :class:`MbdError`.  The command line turns one
into a single line on stderr (``file:line: message``) and exits with the error's
:attr:`~MbdError.exit_status`: 2 for bad input or usage, 4 for a running system
that does not answer (:class:`StackUnavailableError`).
"""

from __future__ import annotations

from typing import Protocol, TypeVar

__all__ = [
    "MbdError",
    "ModelError",
    "RuleSyntaxError",
    "ObservationError",
    "UsageError",
    "RepairError",
    "StackUnavailableError",
    "Located",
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


class Located(Protocol):
    """Anything that says where it was declared (a :class:`mbd.models.model.Location`)."""

    @property
    def source(self) -> str | None: ...

    @property
    def line(self) -> int | None: ...


_E = TypeVar("_E", bound="MbdError")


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

    @classmethod
    def at(cls: type[_E], message: str, where: Located | None, source: str | None = None) -> _E:
        """The error at ``where`` (its file and line); at ``source`` alone when ``where`` is None."""
        if where is None:
            return cls(message, source)
        return cls(message, where.source or source, where.line)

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
    """The running system does not answer: no robot stack listens on the endpoint, a
    launcher or service does not reply in time, a component does not become ready.

    Not bad input: the command was right and may succeed once the system runs.
    Exit status 4.
    """

    exit_status = 4
