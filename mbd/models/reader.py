"""The model file reader (docs/contracts.md section 1), on the standard library's expat.

Security: files are parsed by :func:`mbd.formats.light_xml.parse_xml_light` (the
rules of :mod:`mbd.formats.safe_xml`: no DOCTYPE, no DTD, no entities, no network), and includes resolve relative to the
including file and may not leave its folder.  The type libraries that ship with the package are included by
name: ``<include library="hardware"/>``.

Everything is checked here, so that what reaches the compiler is a valid
:class:`~mbd.models.model.Model`: names, duplicate and unknown components,
types, port bindings, dependency cycles.  Errors are
:class:`~mbd.errors.ModelError` naming the file and line.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Iterable, Iterator

from mbd.errors import ModelError, quoted
from mbd.formats.files import plain_name, read_head
from mbd.formats.input_file import is_regular_file
from mbd.formats.light_xml import Element, parse_xml_light
from mbd.formats.light_xml import local_name as _local
from mbd.formats.numbers import decimal_number, whole_number
from mbd.logic.formula import Formula, substitute
from mbd.logic.rules import NAME_PATTERN, parse_rule
from mbd.models.attributes import Attributes
from mbd.models.dependencies import check_acyclic
from mbd.models.model import (
    GATE_TYPES,
    VALUE_TYPES,
    Component,
    Connection,
    Declaration,
    Dependency,
    Location,
    Model,
    Output,
    Rule,
    TypeDef,
)

__all__ = ["load_model", "read_model_xml", "LIBRARY_DIR", "check_name", "instantiate"]

#: The type libraries that ship with the package (``<include library="NAME"/>``).
LIBRARY_DIR = Path(__file__).resolve().parent.parent / "library"  # no importlib.resources: 1.7 MB a supervisor keeps
_NAME = re.compile(rf"^(?:{NAME_PATTERN})$")
_KEPT = {"observer": "observers", "repair": "declarations", "launch": "declarations", "test": "declarations"}
_COMPONENT_ATTRS = {
    "name",
    "type",
    "processes",
    "in1",
    "in2",
    "out",
    "inputs",
    "output",
    "description",
    "ros-node",
    "prior",
}


def check_prior(text: str | None, what: str, loc: Location) -> float | None:
    """The ``prior="P"`` fault probability of a component or type (0 < P < 1), None when absent."""
    if text is None:
        return None
    value = decimal_number(text)
    if value is None or not 0.0 < value < 1.0:
        raise ModelError.at(f"prior={quoted(text)} of {what} is not a probability strictly between 0 and 1", loc)
    return value


def check_name(name: str | None, what: str, loc: Location) -> str:
    """``name`` if it is a valid name, else a ModelError at ``loc``."""
    if name is None or name == "":
        raise ModelError.at(f"{what} has no name", loc)
    if not _NAME.match(name):
        raise ModelError.at(f"{what} name {name!r} is not a valid name", loc)
    return name


def _loc(element: Element, source: str) -> Location:
    return Location(source, element.sourceline)


def _declaration(element: Element, source: str) -> Declaration:
    children = tuple(_declaration(child, source) for child in element if isinstance(child.tag, str))
    return Declaration(
        tag=_local(element.tag),
        attributes=dict(element.attrib),
        children=children,
        text=(element.text or "").strip(),
        location=_loc(element, source),
    )


def instantiate(formula: Formula, component: str) -> Formula:
    """A type rule for one component: ``self`` replaced by the component's name."""

    def rename(atom: str) -> str:
        if atom == "self":
            return component
        if "(" in atom:
            head, args = atom[:-1].split("(", 1)
            return f"{head}({','.join(component if a == 'self' else a for a in args.split(','))})"
        return atom

    return substitute(formula, rename)


class _Reader:
    def __init__(self) -> None:
        self.model: Model | None = None
        self.stack: list[Path] = []
        self.type_uses: list[tuple[str, Location]] = []
        self.guards: list[tuple[str, Location]] = []
        self.deferred_rules: list[tuple[str, str, Location]] = []  # (component, type, loc)
        self.referenced: dict[str, Location] = {}

    # -- files -----------------------------------------------------------------------
    def read(self, path: Path, include_loc: Location | None = None) -> None:
        try:
            resolved = path.resolve()
        except (OSError, RuntimeError) as exc:
            raise ModelError(f"cannot resolve the path: {exc}", str(path)) from None
        if resolved in self.stack:
            loc = include_loc or Location(str(path))
            raise ModelError.at(f"include cycle: {path} includes itself", loc)
        source = str(path)
        tree = parse_xml_light(path)
        root = tree.getroot()
        if _local(root.tag) != "model":
            raise ModelError(
                f"wrong root element <{_local(root.tag)}>: a model file has root <model>", source, root.sourceline
            )
        fmt = root.get("format")
        if fmt is not None and fmt != "1":
            raise ModelError(f"unsupported model format {fmt!r} (this version reads format 1)", source, root.sourceline)
        if self.model is None:
            name = root.get("name") or path.stem
            self.model = Model(name=name, source=source)
        self.stack.append(resolved)
        try:
            for element in root:
                if not isinstance(element.tag, str):
                    continue
                self.element(element, path)
        finally:
            self.stack.pop()

    def include(self, element: Element, path: Path) -> None:
        loc = _loc(element, str(path))
        href = element.get("href")
        library = element.get("library")
        if (href is None) == (library is None):
            raise ModelError.at("<include> needs exactly one of href= or library=", loc)
        if library is not None:
            if not _NAME.match(library):
                raise ModelError.at(f"library name {library!r} is not a valid name", loc)
            target = LIBRARY_DIR / f"{library}.xml"
            if not is_regular_file(target):
                known = ", ".join(sorted(p.stem for p in LIBRARY_DIR.glob("*.xml")))
                raise ModelError.at(f"unknown library {library!r} (known: {known})", loc)
            self.read(target, loc)
            return
        assert href is not None
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", href) or href.startswith("//"):
            raise ModelError.at(f"include {href!r} is a URL; only relative paths are allowed", loc)
        if os.path.isabs(href):
            raise ModelError.at(f"include {quoted(href)} is an absolute path; only relative paths are allowed", loc)
        try:
            folder = path.resolve().parent
            target = (folder / href).resolve()
        except (OSError, RuntimeError) as exc:  # a symlink loop, a name too long
            raise ModelError.at(f"include {quoted(href)} cannot be resolved: {exc}", loc) from None
        try:
            target.relative_to(folder)
        except ValueError:
            raise ModelError.at(f"include {quoted(href)} leaves the folder of the including file", loc) from None
        if not is_regular_file(target):
            raise ModelError.at(f"included file {quoted(href)} not found or not a regular file", loc)
        self.read(target, loc)

    # -- elements -----------------------------------------------------------------------
    def element(self, element: Element, path: Path) -> None:
        assert self.model is not None
        tag = _local(element.tag)
        source = str(path)
        loc = _loc(element, source)
        readers = {
            "component": self.component,
            "connection": self.connection,
            "dependency": self.dependency,
            "type": self.typedef,
            "rule": self.rule,
        }
        if tag == "include":
            self.include(element, path)
        elif tag in readers:
            readers[tag](element, loc)
        elif tag in _KEPT:
            getattr(self.model, _KEPT[tag]).append(_declaration(element, source))
        else:
            raise ModelError.at(f"unknown element <{tag}>", loc)

    def _attrs(self, element: Element, allowed: Iterable[str], loc: Location) -> Attributes:
        attributes = Attributes(_local(element.tag), dict(element.attrib), loc)
        attributes.check_known(allowed)
        return attributes

    def _children(
        self, element: Element, tag: str, allowed: Iterable[str], where: str, source: str
    ) -> Iterator[tuple[Element, Location]]:
        """The child elements, each checked to be a ``<tag>`` with only ``allowed`` attributes."""
        for child in element:
            if not isinstance(child.tag, str):
                continue
            cloc = _loc(child, source)
            if _local(child.tag) != tag:
                raise ModelError.at(f"unknown element <{_local(child.tag)}> in {where}", cloc)
            self._attrs(child, allowed, cloc)
            yield child, cloc

    def component(self, element: Element, loc: Location) -> None:
        assert self.model is not None
        self._attrs(element, _COMPONENT_ATTRS, loc)  # unknown attributes are an error
        name = check_name(element.get("name"), "component", loc)
        if name in self.model.components:
            first = self.model.components[name].location
            where = f" (first declared at line {first.line})" if first and first.line else ""
            raise ModelError.at(f"component {name!r} is declared twice{where}", loc)
        processes: int | None = None
        if element.get("processes") is not None:
            text = element.get("processes", "")
            processes = whole_number(text)
            if processes is None:
                raise ModelError.at(f"processes={quoted(text)} of component {name!r} is not a whole number", loc)
        check_prior(element.get("prior"), f"component {name!r}", loc)
        ctype = element.get("type")
        outputs: list[Output] = []
        for child, cloc in self._children(element, "output", {"connection"}, f"component {name!r}", loc.source):
            out = check_name(child.get("connection"), "output connection", cloc)
            inputs: list[str] = []
            for grand, gloc in self._children(child, "input", {"connection"}, f"output {out!r}", loc.source):
                inputs.append(check_name(grand.get("connection"), "input connection", gloc))
                self.referenced.setdefault(inputs[-1], gloc)
            if any(o.connection == out for o in outputs):
                raise ModelError.at(f"component {name!r} declares output {out!r} twice", cloc)
            outputs.append(Output(out, tuple(dict.fromkeys(inputs))))
            self.referenced.setdefault(out, cloc)
        ports: dict[str, str] = {
            k: v for k in ("in1", "in2", "out", "inputs", "output") if (v := element.get(k)) is not None
        }
        if ctype is not None:
            if outputs:
                raise ModelError.at(f"component {name!r} has a type and SAM outputs; give it one or the other", loc)
            if ctype in VALUE_TYPES:
                for port in ("in1", "in2", "out"):
                    check_name(ports.get(port), f"port {port} of {ctype} {name!r}", loc)
                if "inputs" in ports or "output" in ports:
                    raise ModelError.at(f"{ctype} {name!r} takes ports in1, in2 and out", loc)
            elif ctype in GATE_TYPES:
                nets = ports.get("inputs", "").split()
                if not nets:
                    raise ModelError.at(f"gate {name!r} has no inputs= attribute", loc)
                for net in nets:
                    check_name(net, f"input net of gate {name!r}", loc)
                check_name(ports.get("output"), f"output net of gate {name!r}", loc)
                if ctype in ("not", "buf") and len(nets) != 1:
                    raise ModelError.at(f"{ctype} gate {name!r} takes exactly one input", loc)
                if {"in1", "in2", "out"} & set(ports):
                    raise ModelError.at(f"gate {name!r} takes ports inputs and output", loc)
            else:
                check_name(ctype, "type", loc)
                if ports:
                    raise ModelError.at(f"component {name!r} of type {ctype!r} takes no port attributes", loc)
                self.type_uses.append((ctype, loc))
                self.deferred_rules.append((name, ctype, loc))
        elif ports:
            raise ModelError.at(f"component {name!r} binds ports but has no type", loc)
        self.model.components[name] = Component(
            name=name,
            type=ctype,
            processes=processes,
            outputs=tuple(outputs),
            ports=ports,
            attributes=dict(element.attrib),
            location=loc,
        )

    def connection(self, element: Element, loc: Location) -> None:
        assert self.model is not None
        name = check_name(element.get("name"), "connection", loc)
        if name in self.model.connections:
            raise ModelError.at(f"connection {name!r} is declared twice", loc)
        declared = element.get("kind")
        kind = "event" if declared is None else declared
        self.model.connections[name] = Connection(
            name=name, kind=kind, key=element.get("key"), attributes=dict(element.attrib), location=loc
        )

    def dependency(self, element: Element, loc: Location) -> None:
        assert self.model is not None
        self._attrs(element, {"component", "on", "strength"}, loc)
        component = check_name(element.get("component"), "dependency component", loc)
        on = check_name(element.get("on"), "dependency target", loc)
        strength = element.get("strength", "strong")
        if strength not in ("strong", "weak"):
            raise ModelError.at(f"dependency strength {strength!r} is neither 'strong' nor 'weak'", loc)
        if component == on:
            raise ModelError.at(f"dependency cycle: {component} depends on itself", loc)
        self.model.dependencies.append(Dependency(component, on, strength, loc))

    def typedef(self, element: Element, loc: Location) -> None:
        assert self.model is not None
        self._attrs(element, {"name", "description", "prior"}, loc)
        name = check_name(element.get("name"), "type", loc)
        prior = check_prior(element.get("prior"), f"type {name!r}", loc)
        if name in VALUE_TYPES or name in GATE_TYPES:
            raise ModelError.at(f"type {name!r} is built in and cannot be redefined", loc)
        if name in self.model.types:
            raise ModelError.at(f"type {name!r} is declared twice", loc)
        rules: list[tuple[str, Location | None]] = []
        for child, cloc in self._children(element, "rule", set(), f"type {name!r}", loc.source):
            text = child.text or ""
            parse_rule(text, cloc.source, cloc.line)  # syntax errors point at the type
            rules.append((text, cloc))
        self.model.types[name] = TypeDef(name, tuple(rules), loc, prior)

    def rule(self, element: Element, loc: Location) -> None:
        assert self.model is not None
        self._attrs(element, {"component"}, loc)
        text = element.text or ""
        formula = parse_rule(text, loc.source, loc.line)
        guard = element.get("component")
        if guard is not None:
            check_name(guard, "rule component", loc)
            self.guards.append((guard, loc))
        self.model.rules.append(Rule(text=" ".join(text.split()), formula=formula, guard=guard, location=loc))

    # -- whole-model checks -------------------------------------------------------------
    def finish(self) -> Model:
        model = self.model
        assert model is not None
        for ctype, loc in self.type_uses:
            if ctype not in model.types:
                raise ModelError.at(f"unknown component type {ctype!r}", loc)
        for guard, loc in self.guards:
            if guard not in model.components:
                raise ModelError.at(f"rule names unknown component {guard!r}", loc)
        for name, ctype, _loc in self.deferred_rules:
            for text, rloc in model.types[ctype].rules:
                formula = instantiate(
                    parse_rule(text, rloc.source if rloc else None, rloc.line if rloc else None), name
                )
                model.rules.append(Rule(" ".join(text.split()), formula, guard=name, location=rloc))
        for dep in model.dependencies:
            for end in (dep.component, dep.on):
                if end not in model.components:
                    loc = dep.location or Location(model.source)
                    raise ModelError.at(f"dependency names unknown component {end!r}", loc)
        check_acyclic(model)
        for name, loc in self.referenced.items():
            if name not in model.connections:
                model.connections[name] = Connection(name=name, location=loc)
        return model


def read_model_xml(path: str | os.PathLike[str]) -> Model:
    """Read a model XML file (and its includes) into a checked :class:`Model`."""
    reader = _Reader()
    reader.read(Path(path))
    return reader.finish()


def load_model(path: str | os.PathLike[str]) -> Model:
    """Read any model file: model XML, ISCAS ``.bench`` netlist or DXC system catalog."""
    text_path = str(path)
    if plain_name(path).lower().endswith(".bench"):
        from mbd.models.bench import read_bench

        return read_bench(text_path)
    tree_root = _peek_root(Path(path))
    if tree_root == "systemCatalog":
        from mbd.models.dxc import read_system

        return read_system(text_path)
    return read_model_xml(path)


def _peek_root(path: Path) -> str:
    """The local name of the root element, or "" when it cannot be seen cheaply."""
    head = read_head(path)
    match = re.search(rb"<(?![?!])(?:[A-Za-z_][\w.-]*:)?([A-Za-z_][\w.-]*)", head)
    return match.group(1).decode() if match else ""
