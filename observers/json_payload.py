"""JSON samples parsed fast, with the standard library's meaning.

The observers parse every JSON sample they watch (about 130 a second on the idle robot
stack, a laser scan among them): :func:`load_json` parses with orjson, about six times
faster than :func:`json.loads` on those samples, and falls back to :func:`json.loads`
when orjson refuses.  orjson accepts only strict JSON (RFC 8259), a subset of what
:func:`json.loads` accepts (``NaN``, ``Infinity``, lone surrogates, UTF-16), so the
error, when there is one, is :func:`json.loads`'s own.  One place where orjson reads
differently: an integer beyond 64 bits becomes a float, so a payload with a run of 19
digits is left to :func:`json.loads` (the property tests check both against each other).
That run is looked for with :meth:`bytes.translate` (every digit to ``0``, everything else to a
space) and a substring search, two passes in C: on the laser's 2.6 kB scan 3 us, where the
regular expression ``[0-9]{19}`` took 36 us, more than the parse itself (10 us).

A sample watched by several observers (``MotionDelta``: its period and two values) is
parsed once: :func:`load_json` remembers the last payload it parsed and its value, and
answers the same bytes again with the same value, so its callers only read what it returns.

A periodic observer needs no value, only whether its sample is one JSON object:
:func:`is_json_object` asks orjson alone (one call in C, none of the checks above) and
:func:`json.loads` only when orjson refuses.
"""

from __future__ import annotations

import json
from typing import Any

import orjson

__all__ = ["is_json_object", "load_json"]

#: Every ASCII digit to ``0``, every other byte to a space (:meth:`bytes.translate`).
_DIGITS_AS_ZERO = bytes(48 if 48 <= byte <= 57 else 32 for byte in range(256))
#: 19 digits in a row once translated: perhaps an integer orjson would read as a float.
_LONG_NUMBER = b"0" * 19


def _has_long_number(data: bytes) -> bool:
    """``data`` holds a run of at least 19 ASCII digits."""
    return len(data) >= 19 and _LONG_NUMBER in data.translate(_DIGITS_AS_ZERO)


#: The last payload :func:`load_json` parsed and its value (one tuple: replaced whole, read without a lock).
_last: tuple[bytes | str, object] = (b"", None)


def load_json(payload: bytes | str) -> Any:
    """``json.loads(payload)``, computed by orjson where orjson can; the value is shared with
    the next caller of the same payload, so it is read, never changed."""
    global _last
    last_payload, last_value = _last
    if type(payload) is type(last_payload) and payload == last_payload:
        return last_value
    value = _parse(payload)
    _last = (payload, value)
    return value


def _parse(payload: bytes | str) -> Any:
    data = payload.encode("utf-8", "surrogatepass") if isinstance(payload, str) else payload
    if _has_long_number(data):
        return json.loads(payload)
    try:
        return orjson.loads(payload)
    except (orjson.JSONDecodeError, RecursionError):
        return json.loads(payload)


def is_json_object(data: bytes) -> bool:
    """Whether ``json.loads(data)`` is a dict (and raises nothing).

    orjson accepts a subset of what :func:`json.loads` accepts, and where it accepts it
    reads the same top-level type (an integer beyond 64 bits changes nothing there), so
    orjson decides alone unless it refuses."""
    try:
        return type(orjson.loads(data)) is dict
    except (orjson.JSONDecodeError, RecursionError):
        pass
    try:
        return isinstance(json.loads(data), dict)
    except (ValueError, RecursionError):  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        return False
