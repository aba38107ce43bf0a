"""The registry of observer kinds: the entry-point group ``mbd.observers``.

The stock kinds are registered in that group by this distribution's own
``pyproject.toml``, and also known here directly, so they work from a source tree
that was never installed.  Another package adds a kind by registering an
:class:`mbd.observers.observer.Observer` subclass under its kind name.  A plugin that
fails to load, or is not an observer class, is skipped and reported, never fatal
(the habit of networkx's backends and trio's instruments).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from importlib.metadata import entry_points

from mbd.observers.observer import Observer

__all__ = ["ENTRY_POINT_GROUP", "STOCK_KINDS", "Registry", "load_registry"]

ENTRY_POINT_GROUP = "mbd.observers"

#: The stock kinds: kind name -> ``module:Class``.
STOCK_KINDS: dict[str, str] = {
    "periodic": "mbd.observers.periodic:PeriodicObserver",
    "conditional": "mbd.observers.conditional:ConditionalObserver",
    "processes": "mbd.observers.processes:ProcessObserver",
    "calls": "mbd.observers.calls:CallsObserver",
    "liveliness": "mbd.observers.liveliness:LivelinessObserver",
    "value": "mbd.observers.value:ValueObserver",
    "can": "mbd.observers.can:CanObserver",
    "resources": "mbd.observers.resources:ResourcesObserver",
    "http": "mbd.observers.http:HttpObserver",
    "tcp": "mbd.observers.tcp:TcpObserver",
    "command": "mbd.observers.command:CommandObserver",
}


def _load_reference(reference: str) -> object:
    module_name, _, attribute = reference.partition(":")
    target: object = importlib.import_module(module_name)
    for part in attribute.split("."):
        target = getattr(target, part)
    return target


@dataclass
class Registry:
    """Observer kinds by name, and the plugins that could not be loaded (``problems``)."""

    kinds: dict[str, type[Observer]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    #: Kinds whose plugin was found but could not be used.
    broken: set[str] = field(default_factory=set)

    def get(self, kind: str) -> type[Observer] | None:
        return self.kinds.get(kind)

    def add(self, kind: str, loaded: object, origin: str) -> None:
        """Register ``loaded`` under ``kind`` if it is an observer class, else report it."""
        if not (isinstance(loaded, type) and issubclass(loaded, Observer)):
            self.problems.append(f"observer plugin {kind!r} ({origin}) is not an Observer subclass: disabled")
            self.broken.add(kind)
            return
        self.kinds[kind] = loaded


def load_registry(group: str = ENTRY_POINT_GROUP, include_stock: bool = True) -> Registry:
    """Every observer kind: the stock ones, then those of the entry-point ``group``.

    An entry point that fails to import (or is not an observer class) is left out
    and described in :attr:`Registry.problems`.
    """
    registry = Registry()
    if include_stock:
        for kind, reference in STOCK_KINDS.items():
            registry.add(kind, _load_reference(reference), reference)
    try:
        found = list(entry_points(group=group))
    except Exception as problem:  # a broken distribution's metadata
        registry.problems.append(f"cannot read the entry points of {group!r}: {problem}")
        found = []
    for entry_point in found:
        if include_stock and STOCK_KINDS.get(entry_point.name) == entry_point.value:
            continue
        try:
            loaded = entry_point.load()
        except Exception as problem:
            registry.problems.append(
                f"observer plugin {entry_point.name!r} ({entry_point.value}) failed to load:"
                f" {type(problem).__name__}: {problem}: disabled"
            )
            registry.broken.add(entry_point.name)
            continue
        registry.add(entry_point.name, loaded, entry_point.value)
    return registry
