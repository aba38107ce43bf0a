"""``mbd compile MODEL``: the theory a model compiles to, as text, DIMACS or JSON."""

from __future__ import annotations

import argparse

from mbd.cli.common import Subcommands, console, print_json
from mbd.logic.theory import Theory
from mbd.models.compiler import compile_model, sam_clauses_text
from mbd.models.reader import load_model

__all__ = ["register", "run", "dimacs", "theory_json"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser("compile", help="show the theory a model compiles to")
    parser.add_argument("model", metavar="MODEL")
    parser.add_argument("--format", choices=("text", "dimacs", "json"), default="text")
    parser.set_defaults(handler=run)


def dimacs(theory: Theory) -> str:
    lines = [f"c model {theory.name}"]
    for index, name in enumerate(theory.atoms[1:], start=1):
        lines.append(f"c atom {index} {name}")
    for index, component in enumerate(theory.components):
        lines.append(f"c component {component} {theory.ab[index]}")
    for v in theory.values:
        lines.append(f"c value {theory.components[v.component]} {v.kind} {v.in1} {v.in2} {v.out}")
    lines.append(f"p cnf {theory.num_atoms} {len(theory.clauses)}")
    lines.extend(" ".join(map(str, clause)) + " 0" for clause in theory.clauses)
    return "\n".join(lines) + "\n"


def theory_json(theory: Theory) -> dict[str, object]:
    return {
        "model": theory.name,
        "horn": theory.is_horn(),
        "atoms": theory.atoms[1:],
        "components": {name: theory.ab[i] for i, name in enumerate(theory.components)},
        "clauses": [list(c) for c in theory.clauses],
        "values": [
            {"component": theory.components[v.component], "type": v.kind, "in1": v.in1, "in2": v.in2, "out": v.out}
            for v in theory.values
        ],
    }


def run(args: argparse.Namespace) -> int:
    theory = compile_model(load_model(args.model))
    if args.format == "dimacs":
        print(dimacs(theory), end="")
    elif args.format == "json":
        print_json(theory_json(theory))
    else:
        out = console()
        out.print(
            f"# model {theory.name}: {len(theory.components)} components, {theory.num_atoms} atoms, "
            f"{len(theory.clauses)} clauses, {'Horn' if theory.is_horn() else 'not Horn'}",
            markup=False,
        )
        for line in sam_clauses_text(theory):
            out.print(line, markup=False)
        for v in theory.values:
            op = "+" if v.kind == "adder" else "*"
            out.print(f"not AB({theory.components[v.component]}) implies {v.out} = {v.in1} {op} {v.in2}", markup=False)
    return 0
