"""Observation files (docs/contracts.md section 2) and their validation against a theory.

``{"observations": {"correct(MotionDelta)": false, "a": 3}}``: booleans for
propositional atoms, numbers for value ports.  An atom the model lacks is an
error (it is almost always a typo).  A DXC scenario file (``.scn``) is an
observation file too: its last ``sensors`` line.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any, Mapping

from mbd.errors import ObservationError, quoted
from mbd.formats import strict_json
from mbd.formats.files import plain_name, read_text
from mbd.logic.rules import canonical_atom
from mbd.logic.theory import Theory

if TYPE_CHECKING:
    from fractions import Fraction  # imported by _number: only a model with value ports reads numbers

__all__ = ["load_observations", "validate_observations", "Observations"]

Observations = Mapping[str, "bool | Fraction"]


def _line_of(text: str, key: str) -> int | None:
    """The line of the first occurrence of ``"key"`` in a JSON text."""
    needle = json.dumps(key)
    at = text.find(needle)
    if at < 0:
        at = text.find(key)
    return None if at < 0 else text.count("\n", 0, at) + 1


def _first_line(text: str) -> int:
    """The line of the first character that is not white space (where the top-level value starts)."""
    stripped = len(text) - len(text.lstrip())
    return text.count("\n", 0, stripped) + 1


def _number(value: Any) -> Fraction:
    from fractions import Fraction

    if isinstance(value, int):
        return Fraction(value)
    return Fraction(str(value))  # exact decimal reading of a JSON float


def validate_observations(
    raw: Mapping[str, Any], theory: Theory, source: str | None = None, text: str | None = None
) -> Observations:
    """Canonical observations; ObservationError for unknown atoms or wrong value kinds."""
    out: dict[str, bool | Fraction] = {}
    abs_ = theory.ab_atoms()
    index = theory.index
    ports = theory.value_ports
    for key, value in raw.items():
        if value is True or value is False:  # the common case, checked fast
            atom = index.get(key) if isinstance(key, str) else None
            if atom is not None and atom not in abs_ and key[0] != "_" and key not in ports:
                if out.get(key, value) != value:
                    raise ObservationError(
                        f"observation {quoted(key)} is given twice with different values",
                        source,
                        _line_of(text, key) if text is not None else None,
                    )
                out[key] = value
                continue
        line = _line_of(text, key) if text is not None else None
        if not isinstance(key, str):
            raise ObservationError(f"observation name {quoted(key)} is not a string", source, line)
        name = canonical_atom(key)
        if name in theory.value_ports:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ObservationError(
                    f"value port {quoted(key)} needs a number, not {quoted(json.dumps(value))}", source, line
                )
            if isinstance(value, float) and (value != value or value in (float("inf"), float("-inf"))):
                raise ObservationError(f"value port {quoted(key)} has no finite value", source, line)
            out[name] = _number(value)
            continue
        atom = theory.index.get(name)
        if atom is None or name.startswith("_"):
            raise ObservationError(
                f"unknown atom {quoted(key)}: the model {quoted(theory.name)} has no such atom", source, line
            )
        if atom in abs_:
            raise ObservationError(f"{quoted(key)} is a diagnosis atom, not an observation", source, line)
        if not isinstance(value, bool):
            raise ObservationError(
                f"observation {quoted(key)} needs true or false, not {quoted(json.dumps(value))}", source, line
            )
        if name in out and out[name] != value:
            raise ObservationError(f"observation {quoted(key)} is given twice with different values", source, line)
        out[name] = value
    return out


def load_observations(path: str | os.PathLike[str], theory: Theory) -> Observations:
    """Read and validate an observation file (JSON, or a DXC ``.scn``)."""
    source = str(path)
    if plain_name(source).lower().endswith(".scn"):
        from mbd.models.dxc import check_sensors, read_scenario_file

        scenario = read_scenario_file(source)
        check_sensors(scenario, theory.index)  # an unknown sensor is named with its line
        return validate_observations(scenario.observations, theory, source)
    text = read_text(path, "observation file", ObservationError)
    try:
        data = strict_json.loads(text, source, ObservationError, object_pairs_hook=_no_duplicates)
    except _DuplicateKey as exc:
        raise ObservationError(
            f"observation {quoted(exc.key)} is given twice", source, _line_of(text, exc.key)
        ) from None
    if not isinstance(data, dict) or "observations" not in data:
        raise ObservationError('expected a JSON object {"observations": {...}}', source, _first_line(text))
    unknown = [k for k in data if k != "observations"]
    if unknown:
        raise ObservationError(f"unknown top-level key {quoted(unknown[0])}", source, _line_of(text, unknown[0]))
    raw = data["observations"]
    if not isinstance(raw, dict):
        raise ObservationError('"observations" must be an object of atom names', source, _line_of(text, "observations"))
    return validate_observations(raw, theory, source, text)


class _DuplicateKey(Exception):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out
