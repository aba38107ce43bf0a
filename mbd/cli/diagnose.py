"""``mbd diagnose MODEL OBS``: the diagnoses of one observation set."""

from __future__ import annotations

import argparse
from typing import Any

from rich.markup import escape

from mbd.cli.common import Subcommands, console, non_negative_int, positive_float, positive_int, print_json
from mbd.models.observations import load_observations
from mbd.models.reader import load_model
from mbd.provers.select import PROVERS
from mbd.search.diagnose import ENGINES, Diagnoser, DiagnosisResult

__all__ = ["register", "run", "render_text"]


def register(subparsers: Subcommands) -> None:
    parser = subparsers.add_parser(
        "diagnose",
        help="find the faulty components",
        description="Diagnose a model (XML, .bench, DXC catalog) against observations (JSON or .scn).",
    )
    parser.add_argument("model", metavar="MODEL")
    parser.add_argument("observations", metavar="OBS")
    parser.add_argument(
        "--all",
        action="store_true",
        dest="all_minimal",
        help="every subset-minimal diagnosis (default: all minimum-cardinality ones)",
    )
    parser.add_argument(
        "--max-card", type=non_negative_int, default=None, metavar="K", help="largest diagnosis size to search"
    )
    parser.add_argument("--engine", choices=ENGINES, default="auto")
    parser.add_argument(
        "--prover",
        choices=PROVERS,
        default="auto",
        help="consistency checks of hs-dag: LTUR (Horn theories), SAT, or chosen per theory",
    )
    parser.add_argument(
        "--max-nodes",
        type=positive_int,
        default=None,
        metavar="N",
        help="largest number of hitting-set DAG nodes to label (hs-dag)",
    )
    parser.add_argument(
        "--timeout",
        type=positive_float,
        default=None,
        metavar="S",
        help="seconds; past it the best answer so far is reported with complete false",
    )
    parser.add_argument(
        "--max-diagnoses",
        type=non_negative_int,
        default=None,
        metavar="N",
        help="list at most N diagnoses (the size and groups still cover all)",
    )
    parser.add_argument("--format", choices=("text", "json"), default="text")
    parser.add_argument(
        "--rank",
        action="store_true",
        help="order the diagnoses most probable first, with their posteriors (priors: docs/ambiguity.md)",
    )
    parser.add_argument(
        "--next",
        action="store_true",
        dest="next_observation",
        help="rank the unobserved observable atoms by expected entropy (implies --rank)",
    )
    parser.add_argument(
        "--explain",
        action="store_true",
        help="say why each component is suspected: its conflicts and what makes each one",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    diagnoser = Diagnoser(model, engine=args.engine, prover=args.prover)
    observations = load_observations(args.observations, diagnoser.theory)
    result = diagnoser.diagnose(
        observations,
        all_minimal=args.all_minimal,
        max_card=args.max_card,
        timeout=args.timeout,
        max_nodes=args.max_nodes,
        validated=True,
    )
    upcoming = None
    if args.rank or args.next_observation:
        diagnoser.rank(result, observations)
    if args.next_observation:
        upcoming = diagnoser.next_observations(result, observations)
    if args.explain:
        from mbd.explain import explain, render_explanation

        explanation = explain(model, observations, diagnoser=diagnoser, result=result, validated=True)
        if args.format == "json":
            print_json(explanation.to_json(args.max_diagnoses))
        else:
            render_text(result, args.all_minimal, args.max_diagnoses)
            console().print("\n".join(render_explanation(explanation)), markup=False)
    elif args.format == "json":
        document = result.to_json(args.max_diagnoses)
        if upcoming is not None:
            document["next"] = [
                {"atom": c.atom, "expected_entropy": round(c.expected_entropy, 6), "p_true": round(c.p_true, 6)}
                for c in upcoming
            ]
        print_json(document)
    else:
        render_text(result, args.all_minimal, args.max_diagnoses)
        if upcoming is not None:
            render_next(upcoming)
    return result.exit_status


def render_next(upcoming: list[Any], shown: int = 10) -> None:
    """The best observations to take next, with their expected entropies."""
    out = console()
    if not upcoming:
        out.print("next: no unobserved observable atom.")
        return
    out.print("next observation (expected entropy in bits, lowest first):")
    for candidate in upcoming[:shown]:
        out.print(
            f"  {escape(candidate.atom)}  {candidate.expected_entropy:.4f}  "
            f"(true with probability {candidate.p_true:.3f})"
        )
    if len(upcoming) > shown:
        out.print(f"  ... {len(upcoming) - shown} more")


def _set(names: list[str]) -> str:
    return "{" + ", ".join(names) + "}"


def render_text(result: DiagnosisResult, all_minimal: bool = False, max_diagnoses: int | None = None) -> None:
    out = console()
    kind = "minimal" if all_minimal else "minimum-cardinality"
    if result.consistent:
        out.print(f"[bold green]{escape(result.model)}: no fault[/] - the observations agree with the model.")
    elif result.size:
        n = result.size
        out.print(
            f"[bold red]{escape(result.model)}: fault diagnosed[/] - {n} {kind} diagnos{'is' if n == 1 else 'es'}:"
        )
        shown = result.expand(max_diagnoses)
        probabilities = result.probabilities
        for i, diagnosis in enumerate(shown):
            posterior = f"  p = {probabilities[i]:.4g}" if probabilities is not None else ""
            out.print(f"  {escape(_set(diagnosis))}{posterior}")
        if probabilities is not None and result.ranking is not None:
            ranking = result.ranking
            out.print(
                f"  these cover {ranking.coverage:.4g} of the posterior mass"
                + ("" if ranking.exact else f" (upper bounds, relative error up to {ranking.error:.2g})")
            )
        if len(shown) < n:
            out.print(f"  ... {n - len(shown)} more, in {len(result.groups)} groups (one name from each choice):")
            for choices in result.groups:
                out.print("  " + escape(" x ".join("{" + " | ".join(c) + "}" for c in choices)))
    else:
        out.print(f"[bold yellow]{escape(result.model)}: no diagnosis[/] - {result.why_none}.")
    if result.conflicts:
        out.print("minimal conflicts the search met: " + escape(", ".join(_set(c) for c in result.conflicts)))
    if not result.complete:
        out.print("[yellow]incomplete[/]: a limit stopped the search; more diagnoses may exist.")
    stats = result.stats
    out.print(
        f"engine {result.engine}, {stats.get('checks', 0)} checks, "
        f"{float(stats.get('seconds', 0)) * 1000:.3f} ms (compile {float(stats.get('compile_seconds', 0)) * 1000:.3f} ms)"
    )
