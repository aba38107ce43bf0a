"""Strict JSON for input files and requests: depth checked before parsing, numbers read strictly.

Python's ``json`` recurses once per nesting level (``[`` x 100,000 is a
RecursionError), reads integers of any length (4,301 digits is a ValueError that
is not a JSONDecodeError) and accepts ``NaN`` and ``Infinity``.  :func:`loads`
closes each of these: the nesting is measured on the raw text first
(:func:`json_depth`, no recursion) and refused past :data:`MAX_DEPTH`; integers
longer than :data:`MAX_INT_DIGITS` digits, numbers that overflow to infinity and
the constants ``NaN``/``Infinity`` are refused; every refusal is one
:class:`~mbd.errors.MbdError` of the caller's class naming the file, the line and
the column.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Callable

from mbd.errors import MbdError, quoted

__all__ = ["MAX_DEPTH", "MAX_INT_DIGITS", "json_depth", "parse", "loads", "JsonInputError"]

#: Deepest nesting of arrays and objects accepted.
MAX_DEPTH = 64
#: Longest integer literal accepted (digits).
MAX_INT_DIGITS = 100

_STRING = r'"(?:[^"\\]|\\.)*"'
_STRINGS = re.compile(_STRING, re.DOTALL)
_TOKENS = re.compile(rf"{_STRING}|[\[\]{{}}]", re.DOTALL)
_TOKENS_B = re.compile(rf"{_STRING}|[\[\]{{}}]".encode(), re.DOTALL)

ErrorClass = Callable[..., MbdError]


class JsonInputError(ValueError):
    """A JSON text refused by :func:`parse`: ``message`` and the character ``offset`` it is at."""

    def __init__(self, message: str, offset: int, literal: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.offset = offset
        self.literal = literal


def json_depth(data: str | bytes, limit: int | None = None) -> tuple[int, int]:
    """The deepest nesting of arrays and objects in ``data`` and the offset where it is reached.

    Brackets inside strings do not count.  With ``limit``, the scan stops at the first
    bracket that goes past it.  No recursion: any text is measured.
    """
    tokens = _TOKENS if isinstance(data, str) else _TOKENS_B
    opening = ("[", "{") if isinstance(data, str) else (b"[", b"{")
    closing = ("]", "}") if isinstance(data, str) else (b"]", b"}")
    depth = deepest = where = 0
    for match in tokens.finditer(data):  # type: ignore[arg-type]
        token = match.group()
        if token in opening:
            depth += 1
            if depth > deepest:
                deepest, where = depth, match.start()
                if limit is not None and depth > limit:
                    break
        elif token in closing:
            depth = max(0, depth - 1)
    return deepest, where


def _refuse_constant(name: str) -> Any:
    raise JsonInputError(f"{name} is not a number JSON allows", -1, name)


def _strict_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise JsonInputError(
            f"an integer of {len(text.lstrip('-'))} digits is too long (at most {MAX_INT_DIGITS})", -1, text
        )
    return int(text)


def _strict_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise JsonInputError(f"the number {quoted(text)} is out of range", -1, text)
    return value


def _locate(text: str, error: JsonInputError) -> int:
    """Where the refused literal first occurs outside a string (0 when it cannot be told)."""
    blanked = _STRINGS.sub(lambda m: " " * len(m.group()), text)
    found = blanked.find(error.literal) if error.literal else -1
    return max(0, found)


def parse(text: str, max_depth: int = MAX_DEPTH, **options: Any) -> Any:
    """``json.loads`` made strict; :class:`JsonInputError` (with the offset) for what it refuses."""
    depth, where = json_depth(text, max_depth)
    if depth > max_depth:
        raise JsonInputError(f"nested deeper than {max_depth} levels", where)
    try:
        return json.loads(
            text, parse_constant=_refuse_constant, parse_int=_strict_int, parse_float=_strict_float, **options
        )
    except JsonInputError as error:
        raise JsonInputError(error.message, _locate(text, error)) from None
    except json.JSONDecodeError as error:
        raise JsonInputError(f"not valid JSON: {error.msg}", error.pos) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise JsonInputError(f"nested deeper than {max_depth} levels", 0) from None


def loads(text: str, source: str | None, error: ErrorClass, max_depth: int = MAX_DEPTH, **options: Any) -> Any:
    """Parse ``text`` strictly; what it refuses raises ``error(message, source, line, column)``.

    ``options`` go to ``json.loads`` (``object_pairs_hook``, for instance).
    """
    try:
        return parse(text, max_depth, **options)
    except JsonInputError as refused:
        offset = max(0, refused.offset)
        line = text.count("\n", 0, offset) + 1
        column = offset - (text.rfind("\n", 0, offset) + 1) + 1
        raise error(refused.message, source, line, column) from None
