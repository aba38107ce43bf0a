"""Readers for the DX Competition synthetic track: system catalogs and ``.scn`` scenarios.

A system catalog (root ``systemCatalog``, namespace
``urn:org:dx-competition:system``) declares ports (the sensors), probes
(junctions), wires and gates, and connections between ports, probes and wires.
Gate ``g`` owns the wires ``g.o`` (its output) and ``g.i1 .. g.iK`` (its inputs,
in fan-in order).  Every connected group of ports, probes and wires is one net
and becomes one atom, named after its port if it has one (sensor readings name
ports), else after its probe.  Gates are the components, under the weak fault
model (:mod:`mbd.models.gates`).  A port the catalog leaves unconnected (c2670
``o1..o76``, c7552 ``o1``) is a net of its own that no gate constrains.

A scenario (``.scn``) is a list of statements, one per line:
``sensors @T { i1 = true, ... };``, ``faultInjection @T ... fault = { g = faulty } ...;``,
``ambiguityGroup @T size = N, minCardinality = M, diagnoses = { { g1, g2 }, ... };``
(or ``{ TIMEOUT }``) and ``normalizationFactor = X;``.  The observation is the
last ``sensors`` statement (docs/contracts.md section 2).  Both kinds of file
may be compressed (``.gz``, ``.xz``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable, Iterable

from lxml import etree

from mbd.errors import ModelError, ObservationError
from mbd.formats.files import read_text
from mbd.formats.numbers import decimal_number
from mbd.formats.safe_xml import parse_xml
from mbd.models.model import Component, Location, Model

__all__ = [
    "DXC_NAMESPACE",
    "DXC_GATE_TYPES",
    "gate_type",
    "read_system",
    "read_scenario",
    "read_scenario_file",
    "read_ground_truth",
    "check_sensors",
    "Scenario",
    "AmbiguityGroup",
]

DXC_NAMESPACE = "urn:org:dx-competition:system"
_NS = "{" + DXC_NAMESPACE + "}"

#: DXC component types that are not gates.
_NET_TYPES = frozenset({"port", "probe", "wire"})
#: Fixed-name DXC gate types; ``and2``, ``nand9``, ``xor2`` ... are parsed by :func:`gate_type`.
DXC_GATE_TYPES: dict[str, str] = {"inverter": "not", "buffer": "buf", "not": "not", "buf": "buf"}
_WIDE = re.compile(r"^(and|or|nand|nor|xor|xnor)([0-9]{1,6})$")


def gate_type(dxc_type: str) -> tuple[str, int] | None:
    """``("nand", 2)`` for ``nand2``; ``("not", 1)`` for ``inverter``; None if not a gate."""
    if dxc_type in DXC_GATE_TYPES:
        return DXC_GATE_TYPES[dxc_type], 1
    match = _WIDE.match(dxc_type)
    if match and int(match.group(2)) >= 1:
        return match.group(1), int(match.group(2))
    return None


# -- system catalogs ------------------------------------------------------------------------


def _text(element: etree._Element, tag: str, path: str) -> str:
    child = element.find(_NS + tag)
    if child is None or not (child.text or "").strip():
        raise ModelError(f"<{etree.QName(element).localname}> lacks <{tag}>", path, element.sourceline)
    return (child.text or "").strip()


class _Nets:
    """Union-find over port, probe and wire names."""

    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def add(self, name: str) -> None:
        self.parent.setdefault(name, name)

    def find(self, name: str) -> str:
        root = name
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[name] != root:
            self.parent[name], name = root, self.parent[name]
        return root

    def union(self, a: str, b: str) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


@dataclass
class _Catalog:
    """What a catalog's ``<components>`` declare: nets (port, probe, wire) and gates."""

    path: str
    kinds: dict[str, str] = field(default_factory=dict)  # net node name -> port/probe/wire
    lines: dict[str, int | None] = field(default_factory=dict)  # every name -> its line
    gates: list[tuple[str, str, int, str, int | None]] = field(default_factory=list)  # name, kind, width, type, line


def read_system(path: str) -> Model:
    """Read a DXC system catalog (plain, ``.gz`` or ``.xz``) into a gate-level :class:`Model` (``format="dxc"``)."""
    root = parse_xml(path, "system catalog", huge_tree=True).getroot()
    if etree.QName(root).localname != "systemCatalog" or etree.QName(root).namespace != DXC_NAMESPACE:
        raise ModelError(f"root element must be <systemCatalog> in namespace {DXC_NAMESPACE}", path, root.sourceline)
    system = root.find(f"{_NS}systems/{_NS}system")
    if system is None:
        raise ModelError("system catalog declares no <system>", path, root.sourceline)
    name = _text(system, "systemName", path)
    catalog = _read_components(system, path)
    net_of = _read_nets(system, catalog)
    components, driver = _gates(catalog, net_of)
    inputs, outputs = _ports(catalog, net_of, components, driver)
    return Model(name=name, source=path, components=components, inputs=inputs, outputs=outputs, format="dxc")


def _children(parent: etree._Element | None, tag: str) -> Iterable[etree._Element]:
    """The ``<tag>`` children (in the DXC namespace) of ``parent``, if there is one."""
    for element in parent if parent is not None else ():
        if isinstance(element.tag, str) and element.tag == _NS + tag:
            yield element


def _read_components(system: etree._Element, path: str) -> _Catalog:
    catalog = _Catalog(path)
    for element in _children(system.find(_NS + "components"), "component"):
        cname = _text(element, "name", path)
        ctype = _text(element, "componentType", path)
        if cname in catalog.lines:
            raise ModelError(
                f"component {cname!r} declared twice (first on line {catalog.lines[cname]})", path, element.sourceline
            )
        catalog.lines[cname] = element.sourceline
        if ctype in _NET_TYPES:
            catalog.kinds[cname] = ctype
            continue
        gate = gate_type(ctype)
        if gate is None:
            raise ModelError(f"unknown gate type {ctype!r} of component {cname!r}", path, element.sourceline)
        catalog.gates.append((cname, gate[0], gate[1], ctype, element.sourceline))
    return catalog


def _read_nets(system: etree._Element, catalog: _Catalog) -> Callable[[str], str]:
    """Join connected nodes into nets; the name of the net of a node (its port, else probe, else first wire)."""
    path, kinds = catalog.path, catalog.kinds
    nets = _Nets()
    for node in kinds:
        nets.add(node)
    for element in _children(system.find(_NS + "connections"), "connection"):
        a, b = _text(element, "c1", path), _text(element, "c2", path)
        for end in (a, b):
            if end not in kinds:
                what = "a gate (connect its wires instead)" if end in catalog.lines else "nothing in the system"
                raise ModelError(f"connection end {end!r} names {what}", path, element.sourceline)
        nets.union(a, b)
    members: dict[str, list[str]] = {}
    for node in kinds:
        members.setdefault(nets.find(node), []).append(node)
    net_name: dict[str, str] = {}
    for root_name, nodes in members.items():
        ports = [n for n in nodes if kinds[n] == "port"]
        if len(ports) > 1:
            raise ModelError(
                f"ports {ports[0]!r} and {ports[1]!r} are connected to each other", path, catalog.lines[ports[1]]
            )
        probes = [n for n in nodes if kinds[n] == "probe"]
        net_name[root_name] = (ports or probes or nodes)[0]
    return lambda node: net_name[nets.find(node)]


def _gates(catalog: _Catalog, net_of: Callable[[str], str]) -> tuple[dict[str, Component], dict[str, str]]:
    """The gate components over the nets, and the gate driving each net."""
    path, kinds = catalog.path, catalog.kinds
    driver: dict[str, str] = {}
    components: dict[str, Component] = {}
    for gname, kind, width, ctype, line in catalog.gates:
        out_wire = f"{gname}.o"
        if kinds.get(out_wire) != "wire":
            raise ModelError(f"gate {gname!r} has no output wire {out_wire!r}", path, line)
        out = net_of(out_wire)
        if out in driver:
            raise ModelError(f"net {out!r} is driven by two gates ({driver[out]!r} and {gname!r})", path, line)
        driver[out] = gname
        inputs = []
        for k in range(1, width + 1):
            wire = f"{gname}.i{k}"
            if kinds.get(wire) != "wire":
                raise ModelError(f"gate {gname!r} of type {ctype} has no input wire {wire!r}", path, line)
            inputs.append(net_of(wire))
        extra = f"{gname}.i{width + 1}"
        if extra in kinds:
            raise ModelError(
                f"gate {gname!r} of type {ctype} has more than {width} input wires", path, catalog.lines[extra]
            )
        components[gname] = Component(
            name=gname,
            type=kind,
            ports={"inputs": " ".join(inputs), "output": out},
            attributes={"dxc_type": ctype},
            location=Location(path, line),
        )
    for component in components.values():
        for net in component.gate_inputs:
            if net not in driver and kinds[net] != "port":
                raise ModelError(
                    f"input {net!r} of gate {component.name!r} is driven by nothing",
                    path,
                    component.location.line if component.location else None,
                )
    return components, driver


def _ports(
    catalog: _Catalog, net_of: Callable[[str], str], components: dict[str, Component], driver: dict[str, str]
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The input and output ports; an unconnected ``o`` port is an output that constrains nothing."""
    read_nets = {net for c in components.values() for net in c.gate_inputs}
    inputs: list[str] = []
    outputs: list[str] = []
    for port in (n for n, k in catalog.kinds.items() if k == "port"):
        net = net_of(port)
        if net in driver:
            outputs.append(port)
        elif net in read_nets:
            inputs.append(port)
        elif port.startswith("o"):
            outputs.append(port)
        else:
            inputs.append(port)
    return tuple(inputs), tuple(outputs)


# -- scenarios ------------------------------------------------------------------------------


@dataclass(frozen=True)
class AmbiguityGroup:
    """The ground truth of a scenario: every minimum-cardinality diagnosis, or TIMEOUT."""

    diagnoses: tuple[frozenset[str], ...] | None  # None when TIMEOUT
    min_cardinality: int | None = None
    line: int | None = None

    @property
    def timeout(self) -> bool:
        return self.diagnoses is None


@dataclass
class Scenario:
    """Everything a ``.scn`` file says."""

    source: str
    sensors: list[tuple[int, dict[str, bool], dict[str, int]]] = field(default_factory=list)
    faults: list[str] = field(default_factory=list)
    truth: AmbiguityGroup | None = None
    normalization: float | None = None

    @property
    def observations(self) -> dict[str, bool]:
        """The last ``sensors`` statement: the observation."""
        return dict(self.sensors[-1][1])

    @property
    def sensor_lines(self) -> dict[str, int]:
        """Sensor name -> line of the last ``sensors`` statement."""
        return dict(self.sensors[-1][2])


_STATEMENT = re.compile(
    r"^(sensors|faultInjection|ambiguityGroup|normalizationFactor|commands|"
    r"command)\b(.*?);?\s*$",
    re.DOTALL,
)
_ASSIGN = re.compile(r"^([A-Za-z_][A-Za-z0-9_.\-]*)\s*=\s*(true|false)$")
_BRACED_SETS = re.compile(r"\{([^{}]*)\}")


def _parse_sensors(body: str, source: str, line: int) -> dict[str, bool]:
    match = re.match(r"^\s*@\s*\d+\s*\{(.*)\}\s*$", body, re.DOTALL)
    if not match:
        raise ObservationError("malformed sensors statement: expected 'sensors @T { name = true, ... };'", source, line)
    values: dict[str, bool] = {}
    for part in match.group(1).split(","):
        part = part.strip()
        if not part:
            continue
        assign = _ASSIGN.match(part)
        if not assign:
            raise ObservationError(f"malformed sensor reading {part!r}: expected name = true|false", source, line)
        values[assign.group(1)] = assign.group(2) == "true"
    return values


def _parse_group(body: str, source: str, line: int) -> AmbiguityGroup:
    head, sep, tail = body.partition("diagnoses")
    if not sep:
        raise ObservationError("malformed ambiguityGroup: no 'diagnoses = { ... }'", source, line)
    mc = re.search(r"minCardinality\s*=\s*(-?[0-9]{1,9})\b", head)
    min_card = int(mc.group(1)) if mc else None
    tail = tail.strip()
    if not tail.startswith("="):
        raise ObservationError("malformed ambiguityGroup: expected 'diagnoses = {'", source, line)
    tail = tail[1:].strip()
    if not (tail.startswith("{") and tail.endswith("}")):
        raise ObservationError("malformed ambiguityGroup: diagnoses not in braces", source, line)
    inner = tail[1:-1].strip()
    if inner == "TIMEOUT":
        return AmbiguityGroup(None, None, line)
    sets: list[frozenset[str]] = []
    rest = _BRACED_SETS.sub("", inner).replace(",", "").strip()
    if rest:
        raise ObservationError(f"malformed ambiguityGroup near {rest[:40]!r}", source, line)
    for group in _BRACED_SETS.findall(inner):
        names = [n.strip() for n in group.split(",") if n.strip()]
        sets.append(frozenset(names))
    return AmbiguityGroup(tuple(sets), min_card if min_card is not None and min_card >= 0 else None, line)


def read_scenario_file(path: str) -> Scenario:
    """Parse every statement of a ``.scn`` file (plain, ``.gz`` or ``.xz``); raises :class:`ObservationError` naming the line."""
    text = read_text(path, "scenario", ObservationError)
    scenario = Scenario(source=path)
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("//") or line.startswith("#"):
            continue
        match = _STATEMENT.match(line)
        if not match:
            raise ObservationError(f"malformed scenario line {line[:60]!r}", path, number)
        keyword, body = match.group(1), match.group(2)
        if not line.endswith(";"):
            raise ObservationError(f"scenario statement {keyword} does not end with ';'", path, number)
        if keyword == "sensors":
            values = _parse_sensors(body, path, number)
            scenario.sensors.append((number, values, {k: number for k in values}))
        elif keyword == "faultInjection":
            found = re.search(r"fault\s*=\s*\{([^{}]*)\}", body)
            if found:
                for part in found.group(1).split(","):
                    if "=" in part:
                        scenario.faults.append(part.split("=")[0].strip())
        elif keyword == "ambiguityGroup":
            scenario.truth = _parse_group(body, path, number)
        elif keyword == "normalizationFactor":
            value = re.search(r"=\s*([0-9.eE+-]+)", body)
            factor = decimal_number(value.group(1)) if value else None
            if factor is None:
                raise ObservationError("malformed normalizationFactor", path, number)
            scenario.normalization = factor
    if not scenario.sensors:
        raise ObservationError("scenario has no sensors statement", path)
    return scenario


def read_scenario(path: str) -> dict[str, bool]:
    """The observation of a ``.scn`` file: its last ``sensors`` statement."""
    return read_scenario_file(path).observations


def read_ground_truth(path: str) -> AmbiguityGroup | None:
    """The scenario's ``ambiguityGroup`` (``.timeout`` when its authors hit TIMEOUT), or None."""
    return read_scenario_file(path).truth


def check_sensors(scenario: Scenario, atoms: Iterable[str]) -> None:
    """Raise :class:`ObservationError` naming the line of a sensor that names nothing in the system."""
    known = set(atoms)
    for name, line in scenario.sensor_lines.items():
        if name not in known:
            raise ObservationError(f"sensor {name!r} names nothing in the system", scenario.source, line)
