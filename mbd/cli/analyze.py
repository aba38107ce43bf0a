"""``mbd analyze MODEL``: which faults the declared observers can detect and tell apart."""

from __future__ import annotations

import argparse

from mbd.cli.common import Subcommands, console, print_json
from mbd.models.compiler import compile_model
from mbd.models.reader import load_model
from mbd.ranking.diagnosability import Analysis, analyze

__all__ = ["register", "run", "render_text"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "analyze",
        help="diagnosability: detectable and indistinguishable faults",
        description="For every single fault (and pair with --faults 2): is it detectable with the declared "
        "observers, which faults produce the same observations, and which observations would "
        "tell them apart (docs/ambiguity.md).",
    )
    parser.add_argument("model", metavar="MODEL")
    parser.add_argument(
        "--faults", type=int, choices=(1, 2), default=1, help="analyse single faults (1) or single faults and pairs (2)"
    )
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    theory = compile_model(model)
    analysis = analyze(model, theory, args.faults)
    if args.format == "json":
        print_json(analysis.to_json())
    else:
        render_text(analysis)
    return 0


def _set(names: list[str]) -> str:
    return "{" + ", ".join(names) + "}"


def render_text(analysis: Analysis) -> None:
    out = console()
    faults = analysis.faults
    hidden = [f for f in faults if not f.detectable]
    classes = analysis.classes()
    out.print(
        f"{analysis.model}: {len(faults)} faults, {len(analysis.observable)} observable atoms; "
        f"{len(faults) - len(hidden)} detectable, {len(classes)} classes of faults that cannot be told apart",
        markup=False,
    )
    if hidden:
        out.print("not detectable: " + ", ".join(_set(f.fault) for f in hidden), markup=False)
    for members in classes:
        out.print("indistinguishable: " + " ".join(_set(m) for m in members), markup=False)
    for s in analysis.suggestions[:10]:
        out.print(f"observe {s['observe']}: splits {s['splits']}", markup=False)
    out.print(f"{analysis.seconds * 1000:.1f} ms", markup=False)
