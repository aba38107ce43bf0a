"""Repair planning: from diagnoses to a restart set and the orders to stop and start it.

This is the seed's ``repair`` algorithm (Section 6.4) with the choices of
docs/contracts.md section 4 made explicit:

1. For every diagnosis D, the restart set R(D) is D plus every component that
   strongly depends, directly or transitively (Corollary 5), on a member of D.
2. Every restart set that is a proper subset of another is removed: the seed
   keeps the larger sets "to maximise the chance of repair".  The rest are the
   *candidates*, largest first, ties broken by the sorted names.
3. Step 4 of the seed ("select an element") is made history-aware, as the seed
   suggests at the end of Section 6.4: the first candidate the
   :class:`~mbd.repair.history.RepairHistory` does not show as tried is chosen;
   when every candidate was tried, their union is.
4. Components are started after every chosen component they depend on (strong
   or weak, as declared: weak dependencies are not transitive), in the
   lexicographically smallest such order (networkx's
   ``lexicographical_topological_sort``); they are stopped in the reverse
   order, dependents first (Section 6.5: "first stops the malfunctioning modules
   and all modules which are strongly coupled ... then restarts ... start that
   modules first other modules depending on").

The graph, the start order and the cycle check are
:mod:`mbd.models.dependencies`; a dependency cycle makes every order impossible
and is a :class:`~mbd.errors.ModelError` that names the cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Sequence

import networkx as nx

from mbd.errors import UsageError
from mbd.models.dependencies import check_acyclic, dependency_graph, start_order
from mbd.models.model import Model

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.history import RepairHistory

__all__ = [
    "RestartSet",
    "RepairPlan",
    "restart_set",
    "restart_candidates",
    "plan_repair",
]

#: A restart set: sorted component names.
RestartSet = tuple[str, ...]


@dataclass(frozen=True)
class RepairPlan:
    """What to restart and in which order (docs/contracts.md section 4).

    ``diagnoses`` are the diagnoses the plan was made from (sorted lists),
    ``candidates`` the restart sets (largest first, ties by names), ``chosen``
    the set to restart (sorted), ``start_order`` the order to start it in and
    ``stop_order`` its reverse.  ``tried`` tells whether every candidate had
    already been tried, so that ``chosen`` is their union.
    """

    diagnoses: tuple[tuple[str, ...], ...]
    candidates: tuple[RestartSet, ...]
    chosen: RestartSet
    start_order: tuple[str, ...]
    stop_order: tuple[str, ...]
    all_tried: bool = False
    notes: tuple[str, ...] = field(default=())

    def to_json(self) -> dict[str, list[list[str]] | list[str]]:
        """The object ``mbd repair-plan --format json`` prints."""
        return {
            "diagnoses": [list(d) for d in self.diagnoses],
            "candidates": [list(c) for c in self.candidates],
            "chosen": list(self.chosen),
            "stop_order": list(self.stop_order),
            "start_order": list(self.start_order),
        }


def _check_names(model: Model, names: Iterable[str], what: str) -> None:
    for name in names:
        if name not in model.components:
            raise UsageError(f"{what} names {name!r}, which is not a component of model {model.name!r}")


def restart_set(strong: "nx.DiGraph[str]", diagnosis: Iterable[str]) -> RestartSet:
    """R(D): the diagnosis plus everything that strongly depends on it, transitively."""
    members = set(diagnosis)
    for name in list(members):
        if name in strong:
            members.update(nx.descendants(strong, name))
    return tuple(sorted(members))


def _size_then_names(names: RestartSet) -> tuple[int, RestartSet]:
    return (-len(names), names)


def restart_candidates(
    model: Model, diagnoses: Sequence[Sequence[str]], strong: "nx.DiGraph[str] | None" = None
) -> tuple[RestartSet, ...]:
    """The restart sets of the diagnoses, proper subsets removed, largest first, ties by names."""
    strong = dependency_graph(model, "strong") if strong is None else strong
    sets = {restart_set(strong, d) for d in diagnoses}
    frozen = {s: frozenset(s) for s in sets}
    kept = [s for s in sets if not any(frozen[s] < frozen[t] for t in sets)]
    return tuple(sorted(kept, key=_size_then_names))


def plan_repair(
    model: Model,
    diagnoses: Sequence[Sequence[str]],
    history: "RepairHistory | None" = None,
) -> RepairPlan:
    """Plan the repair of ``diagnoses`` (the seed's ``repair``, Section 6.4; docs/contracts.md section 4).

    ``diagnoses`` are lists of component names (as ``Diagnoser.diagnose``
    returns them); ``[[]]`` (nothing wrong) gives an empty plan.  With a
    ``history``, restart sets it shows as tried are passed over.
    Raises :class:`ModelError` on a dependency cycle and
    :class:`UsageError` when a diagnosis names an unknown component.
    """
    graph = dependency_graph(model)
    check_acyclic(model, graph)
    for d in diagnoses:
        _check_names(model, d, "a diagnosis")
    strong = nx.DiGraph()
    strong.add_nodes_from(graph)
    strong.add_edges_from((u, v) for u, v, dep in graph.edges(data="dependency") if dep.strength == "strong")
    candidates = restart_candidates(model, diagnoses, strong)
    tried = history.tried_sets() if history is not None else frozenset()
    untried = [c for c in candidates if frozenset(c) not in tried]
    all_tried = bool(candidates) and not untried
    if untried:
        chosen: RestartSet = untried[0]
    else:
        chosen = tuple(sorted({name for c in candidates for name in c}))
    order = start_order(model, chosen, graph)
    return RepairPlan(
        diagnoses=tuple(tuple(sorted(d)) for d in diagnoses),
        candidates=candidates,
        chosen=chosen,
        start_order=order,
        stop_order=tuple(reversed(order)),
        all_tried=all_tried,
    )
