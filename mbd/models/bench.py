"""Reader for ISCAS-85 netlists in ``.bench`` form (Brglez and Fujiwara, 1985).

``INPUT(1)``, ``OUTPUT(22)``, ``10 = NAND(1, 3)``; keywords in any case,
``BUFF`` or ``buf``, ``NOT``, ``#`` comments (docs/contracts.md section 1).  One gate
:class:`~mbd.models.model.Component` per gate line, named after the net it
drives; the nets are the atoms.  Gates follow the weak fault model
(:mod:`mbd.models.gates`).
"""

from __future__ import annotations

import re
from pathlib import Path

from mbd.errors import ModelError
from mbd.formats.files import plain_name, read_text
from mbd.models.model import GATE_TYPES, Component, Location, Model

__all__ = ["read_bench", "parse_bench", "BENCH_GATE_TYPES"]

#: ``.bench`` keyword (lower case) -> gate type of :data:`mbd.models.model.GATE_TYPES`.
BENCH_GATE_TYPES: dict[str, str] = {
    "and": "and",
    "or": "or",
    "nand": "nand",
    "nor": "nor",
    "xor": "xor",
    "xnor": "xnor",
    "not": "not",
    "inv": "not",
    "buf": "buf",
    "buff": "buf",
}

_NET = r"[A-Za-z0-9_.\[\]$-]+"
_IO_LINE = re.compile(rf"^(INPUT|OUTPUT)\s*\(\s*({_NET})\s*\)$", re.IGNORECASE)
_GATE_LINE = re.compile(rf"^({_NET})\s*=\s*([A-Za-z]+)\s*\(\s*([^()]*?)\s*\)$")
_NET_ONLY = re.compile(rf"^{_NET}$")


def read_bench(path: str) -> Model:
    """Read a ``.bench`` file (plain, ``.gz`` or ``.xz``); raises :class:`ModelError` naming file and line."""
    return parse_bench(read_text(path, "netlist"), path)


def parse_bench(text: str, source: str = "<input>") -> Model:
    """Parse the text of a ``.bench`` netlist."""
    inputs: list[str] = []
    outputs: list[tuple[str, int]] = []
    input_lines: dict[str, int] = {}
    components: dict[str, Component] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        io = _IO_LINE.match(line)
        if io:
            keyword, net = io.group(1).upper(), io.group(2)
            if keyword == "INPUT":
                if net in input_lines:
                    raise ModelError(f"input {net!r} declared twice (first on line {input_lines[net]})", source, number)
                if net in components:
                    raise ModelError(
                        f"net {net!r} is driven by two gates: input and gate on line {_line(components[net])}",
                        source,
                        number,
                    )
                input_lines[net] = number
                inputs.append(net)
            else:
                outputs.append((net, number))
            continue
        gate = _GATE_LINE.match(line)
        if not gate:
            raise ModelError(
                f"malformed line {line!r}: expected INPUT(net), OUTPUT(net) or net = GATE(net, ...)", source, number
            )
        component = _gate(gate, source, number)
        out = component.name
        if out in components:
            raise ModelError(
                f"net {out!r} is driven by two gates (lines {_line(components[out])} and {number})", source, number
            )
        if out in input_lines:
            raise ModelError(
                f"net {out!r} is driven by two gates: a primary input (line {input_lines[out]}) and this gate",
                source,
                number,
            )
        components[out] = component
    driven = set(input_lines) | set(components)
    for component in components.values():
        for net in component.gate_inputs:
            if net not in driven:
                raise ModelError(
                    f"input {net!r} of gate {component.name!r} is driven by nothing", source, _line(component)
                )
    seen: set[str] = set()
    unique_outputs: list[str] = []
    for net, number in outputs:
        if net not in driven:
            raise ModelError(f"output {net!r} is driven by nothing", source, number)
        if net not in seen:
            seen.add(net)
            unique_outputs.append(net)
    name = Path(plain_name(source)).stem if source != "<input>" else "netlist"
    model = Model(
        name=name,
        source=source,
        components=components,
        inputs=tuple(inputs),
        outputs=tuple(unique_outputs),
        format="bench",
    )
    return model


def _gate(gate: re.Match[str], source: str, number: int) -> Component:
    """The gate component of one ``net = GATE(net, ...)`` line."""
    out, keyword, args = gate.group(1), gate.group(2).lower(), gate.group(3)
    kind = BENCH_GATE_TYPES.get(keyword)
    if kind is None:
        raise ModelError(
            f"unknown gate type {gate.group(2)!r} (known: {', '.join(sorted(set(BENCH_GATE_TYPES)))})", source, number
        )
    nets = [a.strip() for a in args.split(",")] if args.strip() else []
    if not nets or any(not _NET_ONLY.match(n) for n in nets):
        raise ModelError(f"malformed gate inputs {args!r} on gate {out!r}", source, number)
    if kind in ("not", "buf") and len(nets) != 1:
        raise ModelError(f"gate {out!r} of type {keyword} needs exactly one input, has {len(nets)}", source, number)
    assert kind in GATE_TYPES
    return Component(
        name=out, type=kind, ports={"inputs": " ".join(nets), "output": out}, location=Location(source, number)
    )


def _line(component: Component) -> int | None:
    return component.location.line if component.location else None
