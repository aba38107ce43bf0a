"""The dependency graph of a model: restart spread, start order, start waves, cycles.

``<dependency component="GL" on="LASER" strength="strong"/>`` says that GL
depends on LASER (seed Section 6.4, Corollary 5: restarting LASER requires
restarting GL when the dependency is strong).  The graph has an edge
``on -> component`` for every dependency: the direction in which a restart
spreads and the order in which components start (seed Section 6.5: "start that
modules first other modules depending on").  The model reader, the repair
planner and the robot launcher all use this one module.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import networkx as nx

from mbd.errors import ModelError
from mbd.models.model import Model

__all__ = ["dependency_graph", "check_acyclic", "start_order", "start_waves"]


def dependency_graph(model: Model, strength: str | None = None) -> "nx.DiGraph[str]":
    """The dependency graph: an edge ``on -> component`` for every dependency.

    ``strength`` keeps only ``"strong"`` or ``"weak"`` edges; None keeps both.
    Every component of the model is a node.  Edge attribute ``dependency``
    holds the declaring :class:`~mbd.models.model.Dependency` (the strong one,
    if a pair is declared both ways).
    """
    graph: nx.DiGraph[str] = nx.DiGraph()
    graph.add_nodes_from(model.components)
    for dep in model.dependencies:
        if strength is not None and dep.strength != strength:
            continue
        known = graph.get_edge_data(dep.on, dep.component)
        if known is None or (dep.strength == "strong" and known["dependency"].strength != "strong"):
            graph.add_edge(dep.on, dep.component, dependency=dep)
    return graph


def check_acyclic(model: Model, graph: "nx.DiGraph[str] | None" = None) -> None:
    """Raise :class:`ModelError` naming a dependency cycle (strong or weak), if the model has one.

    The cycle is named in the direction of the declarations (``A depends on B
    depends on A``) at the file and line of its first declared dependency.
    """
    graph = dependency_graph(model) if graph is None else graph
    try:
        cycle = nx.find_cycle(graph)
    except nx.NetworkXNoCycle:
        return
    names = [cycle[0][0]] + [edge[1] for edge in cycle]  # on -> component: read backwards
    names.reverse()
    declared = [graph.edges[u, v]["dependency"] for u, v, *_ in cycle if "dependency" in graph.edges[u, v]]
    located = [d for d in declared if d.location is not None]
    first = min(located, key=lambda d: d.location.line or 0) if located else None
    raise ModelError.at(
        "dependency cycle: " + " depends on ".join(names) + "; dependencies must not form a cycle",
        first.location if first is not None else None,
        model.source,
    )


def start_order(model: Model, chosen: Iterable[str], graph: "nx.DiGraph[str] | None" = None) -> tuple[str, ...]:
    """The lexicographically smallest order starting each chosen component after those it depends on.

    Only dependencies (strong or weak) between two chosen components constrain
    the order; a component outside the set keeps running and is not waited for.
    """
    graph = dependency_graph(model) if graph is None else graph
    members = set(chosen)
    sub: nx.DiGraph[str] = nx.DiGraph()
    sub.add_nodes_from(members)
    sub.add_edges_from((u, v) for u, v in graph.edges(members) if v in members)
    return tuple(nx.lexicographical_topological_sort(sub, key=str))


def start_waves(model: Model, order: Sequence[str]) -> list[list[str]]:
    """``order`` cut into waves: each component in the first wave after everything it depends on.

    The components of one wave can start together; a wave starts once every
    component it depends on is up (seed Section 6.5).
    """
    graph = dependency_graph(model)
    wave_of: dict[str, int] = {}
    for component in order:
        before = [wave_of[on] for on in graph.predecessors(component) if on in wave_of] if component in graph else []
        wave_of[component] = 1 + max(before, default=-1)
    waves: list[list[str]] = [[] for _ in range(1 + max(wave_of.values(), default=-1))]
    for component in order:
        waves[wave_of[component]].append(component)
    return waves
