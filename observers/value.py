"""The value observer: a hardware predicate from a numeric field of a sample.

Beyond the seed's Section 6.3: Chapter 7's hardware and environment models
observe predicates such as ``obs_move(v)`` or ``obs_wheels(w)``; this observer
grounds one on a number carried by a Zenoh sample, with the predicate hysteresis
of Chapter 5 (:mod:`mbd.observers.hysteresis`), absolute or relative size.
"""

from __future__ import annotations

import json
import math
from typing import Any, ClassVar, Mapping

from mbd.models.model import Declaration, Model
from mbd.observers.hysteresis import Hysteresis
from mbd.observers.json_payload import load_json
from mbd.observers.observer import Clock, Observer, after

__all__ = ["ValueObserver", "extract_number", "MAX_SAMPLE_BYTES"]

#: Largest sample a value observer parses (bytes); larger ones are skipped as problems.
MAX_SAMPLE_BYTES = 1024 * 1024


def extract_number(payload: bytes, path: tuple[str, ...], magnitude: bool) -> float:
    """The number at ``path`` in a JSON payload (the payload itself for ``()``).

    A list of numbers is a vector: its Euclidean norm when ``magnitude``, else
    an error.  Raises ``ValueError`` when there is no such number.
    """
    if len(payload) > MAX_SAMPLE_BYTES:
        raise ValueError(f"a sample of {len(payload)} bytes is over the limit of {MAX_SAMPLE_BYTES}")
    value: Any = load_json(payload)
    for part in path:
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            raise ValueError(f"no field {'.'.join(path)!r}")
    if isinstance(value, bool):
        raise ValueError(f"field {'.'.join(path) or 'payload'!r} is a boolean, not a number")
    if isinstance(value, (int, float)):
        number = float(value)
        return abs(number) if magnitude else number
    if (
        isinstance(value, list)
        and value
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        if not magnitude:
            raise ValueError('the field is a vector: declare magnitude="true" to use its norm')
        return math.sqrt(sum(float(v) * float(v) for v in value))
    raise ValueError(f"field {'.'.join(path) or 'payload'!r} is not a number")


def _sample_bytes(payload: Any) -> bytes:
    """The sample's bytes, or an empty payload (skipped as a problem) when it is over the limit."""
    if len(payload) > MAX_SAMPLE_BYTES:
        return b"<over the sample limit>"
    return bytes(payload.to_bytes())


class ValueObserver(Observer):
    """``<observer kind="value" connection="e" field="speed" atom="obs_move(v)"
    threshold="0.05" [when="above"] [hysteresis="0.02" | hysteresis-rel="0.1"]/>``."""

    kind: ClassVar[str] = "value"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {
            "connection",
            "key",
            "field",
            "threshold",
            "when",
            "magnitude",
            "hysteresis",
            "hysteresis-rel",
            "stale-ms",
        }
    )

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.atoms = (self.text("atom"),)
        if self.optional("connection") is not None:
            self.connection: str | None = self.connection_name()
            self.key = self.connection_key(self.connection)
        else:
            self.connection = None
            self.key = self.text("key")
        field = self.optional("field")
        self.path: tuple[str, ...] = tuple(field.split(".")) if field else ()
        self.threshold = self.number("threshold")
        self.when = self.choice("when", ("above", "below"))
        self.magnitude = self.boolean("magnitude")
        size = self.optional_number("hysteresis")
        relative = self.optional_number("hysteresis-rel")
        if size is not None and relative is not None:
            raise self.error("give hysteresis or hysteresis-rel, not both")
        if (size is not None and size < 0) or (relative is not None and relative < 0):
            raise self.error("a hysteresis size must not be negative")
        self.predicate = Hysteresis(self.threshold, size or 0.0, relative, self.when)
        stale = self.optional_number("stale-ms", positive=True)
        self.stale = stale / 1000.0 if stale is not None else None
        self.last_at: float | None = None
        self.last_value: float | None = None

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:
            self.subscribe(session, self.key, "sample", lambda sample: _sample_bytes(sample.payload))

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        try:
            number = extract_number(payload, self.path, self.magnitude)
        except (ValueError, TypeError, RecursionError) as problem:  # JSONDecodeError is a ValueError
            # a sample that cannot be read tells nothing: the atom is unknown for a while, said once
            reason = f"not JSON: {problem}" if isinstance(problem, json.JSONDecodeError) else str(problem)
            self.unreadable(at, self.key, reason[:120])
            return
        self.last_value = number
        self.last_at = at
        self.reading(self.atoms[0], self.predicate.update(number), at)

    def read(self, now: float) -> Mapping[str, bool | None]:
        # Each sample is one reading (taken in on_event); only staleness is read here.
        if self.last_at is None:
            return {self.atoms[0]: None}
        if self.stale is not None and now > self.last_at + self.stale:
            return {self.atoms[0]: None}
        return {}

    def latency(self) -> float:
        """The slower of its two ways to change: ``debounce`` samples at the connection's
        declared ``rate-hz`` (a new value), or the staleness limit (samples that stopped
        make it unknown); 1 s for either when the model does not say."""
        rate = None
        if self.model is not None and self.connection is not None:
            declared = self.model.connections.get(self.connection)
            raw = declared.attributes.get("rate-hz") if declared is not None else None
            try:
                rate = float(raw) if raw else None
            except ValueError:
                rate = None
        by_samples = self.debounce / rate if rate is not None and rate > 0 else 1.0
        return max(by_samples, self.stale if self.stale is not None else 0.0)

    def next_change(self, now: float) -> float:
        if self.last_at is None or self.stale is None:
            return float("inf")
        deadline = self.last_at + self.stale
        return after(deadline) if now <= deadline else float("inf")
