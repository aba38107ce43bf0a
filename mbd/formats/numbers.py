"""Numbers written in input files, read strictly: ASCII digits only, bounded length, finite.

Python's own readers are generous where input files must not be: ``"²".isdigit()``
is true and ``int("²")`` fails; ``float`` reads ``"١٢"`` (Arabic-Indic digits),
``"1_0"``, ``"nan"`` and ``"1e999"`` (infinity); ``int`` of 4,301 digits raises.
:func:`whole_number` and :func:`decimal_number` accept exactly the plain decimal
spellings a person writes in an XML attribute (surrounding white space allowed)
and return None for anything else, so every caller reports its own error with
its own location.
"""

from __future__ import annotations

import math
import re

__all__ = ["MAX_DIGITS", "whole_number", "integer", "decimal_number"]

#: Most digits a number in an input file may have.
MAX_DIGITS = 18

_WHOLE = re.compile(rf"[0-9]{{1,{MAX_DIGITS}}}")
_SIGNED = re.compile(rf"[+-]?[0-9]{{1,{MAX_DIGITS}}}")
_HEX = re.compile(r"[+-]?0[xX][0-9a-fA-F]{1,16}")
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")


def whole_number(text: str | None) -> int | None:
    """``text`` as a whole number 0 or more in plain ASCII digits (at most :data:`MAX_DIGITS`), else None."""
    if text is None:
        return None
    text = text.strip()
    return int(text) if _WHOLE.fullmatch(text) else None


def integer(text: str | None) -> int | None:
    """``text`` as an integer, decimal or ``0x`` hexadecimal (a CAN id), optionally signed, else None."""
    if text is None:
        return None
    text = text.strip()
    if _SIGNED.fullmatch(text):
        return int(text)
    if _HEX.fullmatch(text):
        return int(text, 16)
    return None


def decimal_number(text: str | None) -> float | None:
    """``text`` as a finite decimal number (``12``, ``-0.5``, ``1e-3``), else None."""
    if text is None:
        return None
    text = text.strip()
    if len(text) > 2 * MAX_DIGITS + 8 or not _DECIMAL.fullmatch(text):
        return None
    value = float(text)
    return value if math.isfinite(value) else None
