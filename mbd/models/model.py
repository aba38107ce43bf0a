"""The in-memory model: what a model file says, before it is compiled to a theory.

The vocabulary is the seed's (Definition 11, the SAM; Chapter 7, typed components):
:class:`Component`, :class:`Connection`, :class:`Dependency`.  Readers for every
file format (model XML, ISCAS ``.bench``, DXC system catalogs) produce a
:class:`Model`; :func:`mbd.models.compiler.compile_model` turns it into a
:class:`mbd.logic.theory.Theory`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

__all__ = [
    "Location",
    "Output",
    "Component",
    "Connection",
    "Dependency",
    "Rule",
    "TypeDef",
    "Declaration",
    "Model",
    "VALUE_TYPES",
    "GATE_TYPES",
]

#: Built-in value components (seed Section 6.1.2): ports ``in1 in2 out``.
VALUE_TYPES = frozenset({"adder", "multiplier"})
#: Built-in gates (weak fault model): ports ``inputs`` (space separated) and ``output``.
GATE_TYPES = frozenset({"and", "or", "nand", "nor", "xor", "xnor", "not", "buf"})


@dataclass(frozen=True)
class Location:
    """Where a thing was declared: file and 1-based line (None when unknown)."""

    source: str
    line: int | None = None


@dataclass(frozen=True)
class Output:
    """One output connection of a SAM component with the inputs that influence it.

    ``inputs`` is the seed's ``in(x, e)`` for this output ``e``.
    """

    connection: str
    inputs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Component:
    """A diagnosable component.

    ``type`` is None for a plain SAM component, a built-in type name
    (:data:`VALUE_TYPES`, :data:`GATE_TYPES`) or a user ``<type>``.
    ``ports`` holds the port bindings of built-in types: ``in1``/``in2``/``out``
    for value components, ``inputs`` (space separated) and ``output`` for gates.
    """

    name: str
    type: str | None = None
    processes: int | None = None
    outputs: tuple[Output, ...] = ()
    ports: Mapping[str, str] = field(default_factory=dict)
    attributes: Mapping[str, str] = field(default_factory=dict)
    location: Location | None = None

    @property
    def gate_inputs(self) -> tuple[str, ...]:
        """The input nets of a gate component."""
        return tuple(self.ports.get("inputs", "").split())

    @property
    def gate_output(self) -> str:
        """The output net of a gate component."""
        return self.ports.get("output", "")


@dataclass(frozen=True)
class Connection:
    """A connection of the SAM: an event, a method call, a data stream.

    ``key`` is the Zenoh key it travels on (used by observers), if declared.
    """

    name: str
    kind: str = "event"
    key: str | None = None
    attributes: Mapping[str, str] = field(default_factory=dict)
    location: Location | None = None


@dataclass(frozen=True)
class Dependency:
    """``component`` depends on ``on``; strong means restarting ``on`` restarts ``component``."""

    component: str
    on: str
    strength: str  # "strong" or "weak"
    location: Location | None = None


@dataclass(frozen=True)
class Rule:
    """A rule of the rule language.

    ``guard`` names the component whose normality guards it (``<rule component=..>``
    or a rule of a ``<type>`` instantiated for a component); None for an
    unguarded structure rule.  ``formula`` is the parsed formula
    (:mod:`mbd.logic.formula`), already instantiated (``self`` replaced).
    """

    text: str
    formula: object
    guard: str | None = None
    location: Location | None = None


@dataclass(frozen=True)
class TypeDef:
    """A user component type: rules over ``self`` that hold while the component is normal.

    ``prior`` is the fault probability of its components (``prior="P"``), None when not declared.
    """

    name: str
    rules: tuple[tuple[str, Location | None], ...] = ()
    location: Location | None = None
    prior: float | None = None


@dataclass(frozen=True)
class Declaration:
    """An element kept for the packages that read it (observers, repair policy, launch).

    ``tag`` is the element name, ``attributes`` its attributes, ``children`` its
    child elements, ``text`` its stripped text content.
    """

    tag: str
    attributes: Mapping[str, str] = field(default_factory=dict)
    children: tuple[Declaration, ...] = ()
    text: str = ""
    location: Location | None = None


@dataclass
class Model:
    """Everything a model file declares.

    ``components`` and ``connections`` keep file order.  ``observers`` are the
    ``<observer>`` elements (read by the supervisor and ``mbd observe`` only);
    ``declarations`` are the other kept elements (``<repair>``, ``<launch>``, ...).
    ``inputs``/``outputs`` are the primary inputs and outputs of a circuit.
    """

    name: str
    source: str
    components: dict[str, Component] = field(default_factory=dict)
    connections: dict[str, Connection] = field(default_factory=dict)
    dependencies: list[Dependency] = field(default_factory=list)
    types: dict[str, TypeDef] = field(default_factory=dict)
    rules: list[Rule] = field(default_factory=list)
    observers: list[Declaration] = field(default_factory=list)
    declarations: list[Declaration] = field(default_factory=list)
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    format: str = "model"  # "model", "bench" or "dxc"

    def strong_dependencies(self) -> list[Dependency]:
        """The strong dependencies, in file order."""
        return [d for d in self.dependencies if d.strength == "strong"]

    def declarations_named(self, tag: str) -> list[Declaration]:
        """Kept declarations with this tag, in file order."""
        return [d for d in self.declarations if d.tag == tag]
