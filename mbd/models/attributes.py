"""Reading the attributes of a model declaration: one set of rules, errors at its file and line.

Every declaration of a model file (``<component>``, ``<observer>``, ``<launch>``,
``<repair>``'s children, ...) is read through :class:`Attributes`, so that the same
spelling means the same everywhere: values are stripped and an empty value is an
absent one; booleans are ``true``/``false`` (also ``yes``/``no``, ``1``/``0``, in any
case); numbers are finite decimals; whole numbers are written in decimal.  A bad
value is an error of the caller's class (:class:`~mbd.errors.ModelError` unless
told otherwise) at the declaration's location.
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping

from mbd.errors import Located, MbdError, ModelError, quoted
from mbd.formats.numbers import decimal_number

__all__ = ["Attributes", "TRUE_WORDS", "FALSE_WORDS"]

TRUE_WORDS = frozenset({"true", "yes", "1"})
FALSE_WORDS = frozenset({"false", "no", "0"})


class Attributes:
    """The attributes of one declaration, read and checked.

    ``what`` names the declaration in messages (``<observer kind='periodic'>``;
    ``<tag>`` by default), ``where`` is its location, ``source`` the file to name
    when the location is unknown, ``error`` the class of the errors raised.
    """

    def __init__(
        self,
        tag: str,
        values: Mapping[str, str],
        where: Located | None = None,
        *,
        what: str | None = None,
        source: str | None = None,
        error: type[MbdError] = ModelError,
    ) -> None:
        self.tag = tag
        self.values = values
        self.where = where
        self.what = what or f"<{tag}>"
        self.source = source
        self.error_class = error

    def error(self, message: str) -> MbdError:
        """An error of this declaration's class at its location."""
        return self.error_class.at(message, self.where, self.source)

    def check_known(self, allowed: Iterable[str]) -> None:
        """Every attribute given is one of ``allowed``."""
        known = set(allowed)
        for name in self.values:
            if name not in known and not known:
                raise self.error(f"{self.what} takes no attributes, not {name!r}")
            if name not in known:
                raise self.error(f"{self.what} has unknown attribute {name!r} (known: {', '.join(sorted(known))})")

    def optional(self, name: str) -> str | None:
        """The stripped value, None when absent or empty."""
        value = self.values.get(name)
        if value is None or value.strip() == "":
            return None
        return value.strip()

    def required(self, name: str) -> str:
        """The stripped value; absent or empty is an error."""
        value = self.optional(name)
        if value is None:
            raise self.error(f"{self.what} needs the attribute {name!r}")
        return value

    def text(self, name: str, default: str | None = None) -> str:
        """The stripped value, else ``default``; required when ``default`` is None."""
        value = self.optional(name)
        if value is not None:
            return value
        if default is None:
            return self.required(name)
        return default

    def number(
        self, name: str, default: float | None = None, minimum: float | None = None, positive: bool = False
    ) -> float:
        """A finite number, else ``default``; required when ``default`` is None."""
        raw = self.optional(name)
        if raw is None:
            return default if default is not None else float(self.required(name))
        found = decimal_number(raw)
        if found is None:
            raise self.error(f"{name}={quoted(raw)} is not a number (a finite decimal)")
        value = found
        if positive and value <= 0:
            raise self.error(f"{name}={quoted(raw)} must be greater than 0")
        if minimum is not None and value < minimum:
            raise self.error(f"{name}={quoted(raw)} must be at least {minimum:g}")
        return value

    def seconds(self, name: str, default: float | None = None, allow_zero: bool = False) -> float:
        """A duration in seconds: positive (or zero with ``allow_zero``)."""
        raw = self.optional(name)
        if raw is None:
            if default is not None:
                return default
            raise self.error(f"{self.what} needs the attribute {name!r}")
        found = decimal_number(raw)
        value = math.nan if found is None else found
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            kind = "a number of seconds, 0 or more" if allow_zero else "a positive number of seconds"
            raise self.error(f"{name} must be {kind}, not {quoted(raw)}")
        return value

    def integer(self, name: str, default: int | None = None, minimum: int | None = None) -> int:
        """A whole number in decimal (or hexadecimal with ``0x``, as CAN identifiers are
        written), else ``default``; required when ``default`` is None."""
        raw = self.optional(name)
        if raw is None:
            if default is not None:
                return default
            raise self.error(f"{self.what} needs the attribute {name!r}")
        body = raw[1:] if raw[:1] in "+-" else raw
        value: int | None = None
        if body.isascii() and body.isdigit() and len(body) <= 18:
            value = int(raw)
        elif (
            body[:2].lower() == "0x"
            and 0 < len(body) - 2 <= 16
            and all(c in "0123456789abcdefABCDEF" for c in body[2:])
        ):
            value = int(raw, 16)
        if value is None or (minimum is not None and value < minimum):
            least = f" of at least {minimum}" if minimum is not None else ""
            raise self.error(f"{name} must be a whole number{least}, not {quoted(raw)}")
        return value

    def boolean(self, name: str, default: bool = False) -> bool:
        """``true``/``false`` (``yes``/``no``, ``1``/``0``), else ``default``."""
        raw = self.optional(name)
        if raw is None:
            return default
        if raw.lower() in TRUE_WORDS:
            return True
        if raw.lower() in FALSE_WORDS:
            return False
        raise self.error(f"{name}={quoted(raw)} is not true or false")

    def choice(self, name: str, choices: tuple[str, ...]) -> str:
        """One of ``choices``; the first is the default."""
        value = self.text(name, choices[0])
        if value not in choices:
            raise self.error(f"{name}={value!r} is not one of {', '.join(choices)}")
        return value
