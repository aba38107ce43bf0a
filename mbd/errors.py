"""The exception hierarchy of mbd.

Every error mbd raises on purpose is an :class:`MbdError`, by meaning:

- bad input or bad usage (exit status 2): :class:`ModelError`,
  :class:`RuleSyntaxError`, :class:`ObservationError`, :class:`UsageError`,
  :class:`RepairError` (a repair policy, launch description or history file);
- the running system failing (exit status 4; the command was right):
  :class:`StackError`, either :class:`StackUnavailableError` (nobody answers in
  time) or :class:`LauncherError` (a launcher or a service answers an error, or an
  answer that is not its protocol's).

The command line turns one into a single line on stderr (``file:line: message``)
and exits with the error's :attr:`~MbdError.exit_status`.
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
    "StackError",
    "StackUnavailableError",
    "LauncherError",
    "Located",
    "format_location",
    "quoted",
    "MAX_MESSAGE_CHARS",
]

#: Longest message an error prints (characters); longer ones are cut in the middle.
MAX_MESSAGE_CHARS = 1000


def quoted(value: object, limit: int = 60) -> str:
    """``repr`` of a value from the input, shortened to about ``limit`` characters.

    Error messages echo what the user wrote; a 2 MB atom name must not come back whole.
    """
    text = repr(value if not isinstance(value, str) else " ".join(value.split()))
    if len(text) <= limit:
        return text
    half = max(8, (limit - 5) // 2)
    return f"{text[:half]}...{text[-half:]} ({len(text)} characters)"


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
        if len(text) > MAX_MESSAGE_CHARS:
            half = MAX_MESSAGE_CHARS // 2 - 10
            text = f"{text[:half]} [...] {text[-half:]}"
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


class StackError(MbdError):
    """The running system failed a request: not bad input, the command was right and
    may succeed once the system runs.  Exit status 4."""

    exit_status = 4


class StackUnavailableError(StackError):
    """The running system does not answer: no robot stack listens on the endpoint, a
    launcher or service does not reply in time, a component does not become ready."""


class LauncherError(StackError):
    """A launcher (or a service a repair action queries) answered an error (``{"error": ...}``,
    "busy") or an answer that is not its protocol's."""
