"""JSON samples parsed fast, with the standard library's meaning.

The observers parse every JSON sample they watch (about 130 a second on the idle robot
stack, a laser scan among them): :func:`load_json` parses with orjson, about six times
faster than :func:`json.loads` on those samples, and falls back to :func:`json.loads`
when orjson refuses.  orjson accepts only strict JSON (RFC 8259), a subset of what
:func:`json.loads` accepts (``NaN``, ``Infinity``, lone surrogates, UTF-16), so the
error, when there is one, is :func:`json.loads`'s own.  One place where orjson reads
differently: an integer beyond 64 bits becomes a float, so a payload with a run of 19
digits is left to :func:`json.loads` (the property tests check both against each other).
"""

from __future__ import annotations

import json
import re
from typing import Any

import orjson

__all__ = ["load_json"]

#: 19 digits in a row: perhaps an integer orjson would read as a float.
_LONG_NUMBER = re.compile(rb"[0-9]{19}")


def load_json(payload: bytes | str) -> Any:
    """``json.loads(payload)``, computed by orjson where orjson can."""
    data = payload.encode("utf-8", "surrogatepass") if isinstance(payload, str) else payload
    if _LONG_NUMBER.search(data) is not None:
        return json.loads(payload)
    try:
        return orjson.loads(payload)
    except (orjson.JSONDecodeError, RecursionError):
        return json.loads(payload)
