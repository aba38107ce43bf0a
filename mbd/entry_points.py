"""Entry points of the installed distributions, read without :mod:`importlib.metadata`.

A long-lived process (``mbd supervise``) looks up a handful of entry points once;
:mod:`importlib.metadata` brings ``email``, ``zipfile`` and ``csv`` along for that
(2.5 MB of a 35 MB budget).  This reads the same files: every ``*.dist-info`` and
``*.egg-info`` folder on :data:`sys.path`, in path order, each distribution once (the
first found, by its normalised name, as :func:`importlib.metadata.entry_points`
does), and its ``entry_points.txt`` (an INI file: ``[group]`` then ``name = value``).
``tests/test_entry_points.py`` compares it with :mod:`importlib.metadata` on the
installed environment.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from dataclasses import dataclass
from typing import Any

__all__ = ["EntryPoint", "entry_points"]

_VALUE = re.compile(r"(?P<module>[\w.]+)\s*(:\s*(?P<attr>[\w.]+)\s*)?(?P<extras>\[.*\])?\s*$")


@dataclass(frozen=True)
class EntryPoint:
    """One entry point: ``name = module:attr`` in ``group``."""

    name: str
    value: str
    group: str

    def load(self) -> Any:
        """Import the module and return the named object (the module itself without ``:attr``)."""
        match = _VALUE.match(self.value)
        if match is None:
            raise ValueError(f"entry point {self.name!r}: {self.value!r} is not module:attr")
        target: Any = importlib.import_module(match.group("module"))
        for part in (match.group("attr") or "").split("."):
            if part:
                target = getattr(target, part)
        return target


def _normalised(folder: str) -> str:
    name = folder.rsplit(".", 1)[0].split("-", 1)[0]
    return re.sub(r"[-_.]+", "_", name).lower()


def _parse(text: str, group: str) -> list[tuple[str, str]]:
    found: list[tuple[str, str]] = []
    section = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line[0] in "#;":
            continue
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1].strip()
            continue
        if section == group and "=" in line:
            name, value = line.split("=", 1)
            found.append((name.strip(), value.strip()))
    return found


def entry_points(group: str) -> list[EntryPoint]:
    """The entry points of ``group`` of every installed distribution."""
    seen: set[str] = set()
    found: list[EntryPoint] = []
    for base in sys.path:
        try:
            names = os.listdir(base or ".")
        except OSError:
            continue
        for folder in names:
            if not folder.endswith((".dist-info", ".egg-info")):
                continue
            distribution = _normalised(folder)
            if distribution in seen:
                continue
            seen.add(distribution)
            try:
                with open(os.path.join(base or ".", folder, "entry_points.txt"), encoding="utf-8") as handle:
                    text = handle.read()
            except OSError:
                continue
            found.extend(EntryPoint(name, value, group) for name, value in _parse(text, group))
    return found
