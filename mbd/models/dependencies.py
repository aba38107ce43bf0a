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

import heapq
from dataclasses import dataclass, field
from graphlib import CycleError, TopologicalSorter
from typing import Iterable, Iterator, Sequence

from mbd.errors import ModelError
from mbd.models.model import Dependency, Model

__all__ = ["DependencyGraph", "dependency_graph", "check_acyclic", "start_order", "start_waves"]


@dataclass
class DependencyGraph:
    """Components and the dependencies between them: an edge ``on -> component`` each.

    Built on the standard library (graphlib for cycles) rather than networkx:
    everything that loads a model, ``mbd supervise`` and every robot service among
    them, reads this graph, and importing networkx costs about 19 MB of resident
    memory, a third of the supervisor's budget.  The live view, which lays graphs
    out, still uses networkx.
    """

    successors: dict[str, dict[str, Dependency]] = field(default_factory=dict)

    def add_node(self, name: str) -> None:
        self.successors.setdefault(name, {})

    def add_edge(self, on: str, component: str, dependency: Dependency) -> None:
        self.add_node(component)
        self.add_node(on)
        self.successors[on][component] = dependency

    def __contains__(self, name: object) -> bool:
        return name in self.successors

    def __iter__(self) -> Iterator[str]:
        return iter(self.successors)

    def edge(self, on: str, component: str) -> Dependency | None:
        return self.successors.get(on, {}).get(component)

    def edges(self) -> Iterator[tuple[str, str, Dependency]]:
        """Every edge ``(on, component, dependency)``."""
        for on, targets in self.successors.items():
            for component, dependency in targets.items():
                yield on, component, dependency

    def predecessors(self, name: str) -> list[str]:
        """What ``name`` depends on directly."""
        return [on for on, targets in self.successors.items() if name in targets]

    def descendants(self, name: str) -> set[str]:
        """Everything that depends on ``name``, directly or through others."""
        seen: set[str] = set()
        todo = list(self.successors.get(name, ()))
        while todo:
            current = todo.pop()
            if current not in seen:
                seen.add(current)
                todo.extend(self.successors.get(current, ()))
        return seen

    def only(self, strength: str) -> DependencyGraph:
        """The same components with only the ``strength`` edges."""
        kept = DependencyGraph({name: {} for name in self.successors})
        for on, component, dependency in self.edges():
            if dependency.strength == strength:
                kept.successors[on][component] = dependency
        return kept

    def find_cycle(self) -> list[str] | None:
        """A cycle as ``[a, b, ..., a]`` along the edges (``on -> component``), or None."""
        sorter: TopologicalSorter[str] = TopologicalSorter()
        for name, targets in self.successors.items():
            sorter.add(name)
            for component in targets:
                sorter.add(component, name)
        try:
            sorter.prepare()
        except CycleError as error:
            # graphlib's cycle: [a, ..., a], each node a predecessor ("on") of the next
            return list(error.args[1])
        return None


def dependency_graph(model: Model, strength: str | None = None) -> DependencyGraph:
    """The dependency graph: an edge ``on -> component`` for every dependency.

    ``strength`` keeps only ``"strong"`` or ``"weak"`` edges; None keeps both.
    Every component of the model is a node.  Each edge holds the declaring
    :class:`~mbd.models.model.Dependency` (the strong one, if a pair is declared
    both ways).
    """
    graph = DependencyGraph({name: {} for name in model.components})
    for dep in model.dependencies:
        if strength is not None and dep.strength != strength:
            continue
        known = graph.edge(dep.on, dep.component)
        if known is None or (dep.strength == "strong" and known.strength != "strong"):
            graph.add_edge(dep.on, dep.component, dep)
    return graph


def check_acyclic(model: Model, graph: DependencyGraph | None = None) -> None:
    """Raise :class:`ModelError` naming a dependency cycle (strong or weak), if the model has one.

    The cycle is named in the direction of the declarations (``A depends on B
    depends on A``) at the file and line of its first declared dependency.
    """
    graph = dependency_graph(model) if graph is None else graph
    cycle = graph.find_cycle()
    if cycle is None:
        return
    declared = [d for u, v in zip(cycle, cycle[1:]) for d in [graph.edge(u, v)] if d is not None]
    names = list(reversed(cycle))  # on -> component: read backwards
    located = [d.location for d in declared if d.location is not None]
    first = min(located, key=lambda where: where.line or 0) if located else None
    raise ModelError.at(
        "dependency cycle: " + " depends on ".join(names) + "; dependencies must not form a cycle",
        first,
        model.source,
    )


def start_order(model: Model, chosen: Iterable[str], graph: DependencyGraph | None = None) -> tuple[str, ...]:
    """The lexicographically smallest order starting each chosen component after those it depends on.

    Only dependencies (strong or weak) between two chosen components constrain
    the order; a component outside the set keeps running and is not waited for.
    Kahn's algorithm with a heap: among the components whose dependencies have
    started, the smallest name goes next.
    """
    graph = dependency_graph(model) if graph is None else graph
    members = set(chosen)
    waiting = {name: 0 for name in members}
    for on, component, _dependency in graph.edges():
        if on in members and component in members:
            waiting[component] += 1
    ready = [name for name, count in waiting.items() if count == 0]
    heapq.heapify(ready)
    order: list[str] = []
    while ready:
        name = heapq.heappop(ready)
        order.append(name)
        for component in graph.successors.get(name, ()):
            if component in members:
                waiting[component] -= 1
                if waiting[component] == 0:
                    heapq.heappush(ready, component)
    if len(order) != len(members):
        raise ModelError.at("dependency cycle among: " + ", ".join(sorted(members - set(order))), None, model.source)
    return tuple(order)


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
