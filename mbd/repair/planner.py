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
   lexicographically smallest such order
   (:func:`mbd.models.dependencies.start_order`); they are stopped in the reverse
   order, dependents first (Section 6.5: "first stops the malfunctioning modules
   and all modules which are strongly coupled ... then restarts ... start that
   modules first other modules depending on").

5. "Is this managed, or a finding?" is decided here and only here.  A
   component is *managed* when the process control runs it (``managed``; by
   default the components the model has a ``<launch>`` for, or, with no
   ``<launch>`` at all, every component without a hardware ``type``).  A
   component with an ``<action>`` in the model's ``<repair>`` (seed Section 7.2:
   a hung encoder is reset) is repaired by that action.  Restart sets keep only
   these two kinds; ``stop_order`` and ``start_order`` name only managed
   components, ``actions`` the hardware actions of the chosen set.  A
   diagnosis that names a component which is neither (the environment, a
   hardware component with no action: seed Section 7.4, the robot is blocked)
   is a *finding*, reported and not repaired; when such a diagnosis has a
   repairable part too, that part is still a candidate.

6. With ``<choose by="probability"/>`` in the model's ``<repair>`` and the diagnoses'
   posteriors given (:mod:`mbd.ranking`), the candidates are the restart sets of the
   diagnoses themselves (no set is dropped for being inside another), in the order of
   their diagnoses' posteriors, most probable first (ties: largest first, then names);
   step 3 then picks the most probable diagnosis' untried restart set instead of the
   largest one, and the union once every one was tried.  Without posteriors, or by
   default, the seed's choice stands.

The graph, the start order and the cycle check are
:mod:`mbd.models.dependencies`; a dependency cycle makes every order impossible
and is a :class:`~mbd.errors.ModelError` that names the cycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Sequence

from mbd.errors import UsageError
from mbd.models.dependencies import DependencyGraph, check_acyclic, dependency_graph, start_order, start_waves
from mbd.models.model import Model
from mbd.repair.policy import RepairPolicy, parse_policy

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.history import RepairHistory

__all__ = [
    "RestartSet",
    "RepairAction",
    "RepairPlan",
    "default_managed",
    "restart_set",
    "restart_candidates",
    "start_order",
    "plan_repair",
]

#: A restart set: sorted component names.
RestartSet = tuple[str, ...]


@dataclass(frozen=True)
class RepairAction:
    """A hardware repair action of the plan: ``action`` (its name) on ``component``.

    ``kind`` ``query``: ask the Zenoh queryable ``key`` with ``payload`` (JSON
    text), answered ``{"ok": true}`` within ``timeout`` s; ``safe-stop``: take
    the policy's safe actions (the robot is brought to a safe stop).
    """

    component: str
    action: str
    kind: str
    key: str = ""
    payload: str = "{}"
    timeout: float = 5.0
    command: str = ""

    def to_json(self) -> dict[str, str]:
        data = {"component": self.component, "action": self.action, "kind": self.kind}
        if self.key:
            data["key"] = self.key
        return data


@dataclass(frozen=True)
class RepairPlan:
    """What to repair and how (docs/contracts.md section 4).

    ``diagnoses`` are the diagnoses the plan was made from (sorted lists),
    ``candidates`` the restart sets (largest first, ties by names; managed and
    actionable components only), ``chosen`` the set to repair (sorted),
    ``start_order`` the order to start its managed components in and
    ``stop_order`` its reverse, ``start_waves`` the start order cut into waves that
    start together, ``actions`` the hardware actions of its other
    components, ``findings`` the diagnoses that name something neither managed
    nor actionable.  ``all_tried`` tells whether every candidate had already
    been tried, so that ``chosen`` is their union.
    """

    diagnoses: tuple[tuple[str, ...], ...]
    candidates: tuple[RestartSet, ...]
    chosen: RestartSet
    start_order: tuple[str, ...]
    stop_order: tuple[str, ...]
    all_tried: bool = False
    actions: tuple[RepairAction, ...] = ()
    findings: tuple[tuple[str, ...], ...] = ()
    #: ``start_order`` cut into waves (:func:`mbd.models.dependencies.start_waves`): the
    #: components of one wave depend on none of each other and start together once the
    #: waves before them are ready.  Empty: one component a wave, in ``start_order``.
    start_waves: tuple[tuple[str, ...], ...] = ()

    @property
    def empty(self) -> bool:
        """Nothing to stop, start or act on (no fault, or only findings)."""
        return not self.start_order and not self.actions

    def to_json(self) -> dict[str, object]:
        """The object ``mbd repair-plan --format json`` prints."""
        return {
            "diagnoses": [list(d) for d in self.diagnoses],
            "candidates": [list(c) for c in self.candidates],
            "chosen": list(self.chosen),
            "stop_order": list(self.stop_order),
            "start_order": list(self.start_order),
            "actions": [a.to_json() for a in self.actions],
            "findings": [{"diagnosis": list(f)} for f in self.findings],
        }


def _check_names(model: Model, names: Iterable[str], what: str) -> None:
    for name in names:
        if name not in model.components:
            raise UsageError(f"{what} names {name!r}, which is not a component of model {model.name!r}")


def restart_set(strong: DependencyGraph, diagnosis: Iterable[str]) -> RestartSet:
    """R(D): the diagnosis plus everything that strongly depends on it, transitively."""
    members = set(diagnosis)
    for name in list(members):
        if name in strong:
            members.update(strong.descendants(name))
    return tuple(sorted(members))


def _size_then_names(names: RestartSet) -> tuple[int, RestartSet]:
    return (-len(names), names)


def restart_candidates(
    model: Model, diagnoses: Sequence[Sequence[str]], strong: DependencyGraph | None = None
) -> tuple[RestartSet, ...]:
    """The restart sets of the diagnoses, proper subsets removed, largest first, ties by names."""
    strong = dependency_graph(model, "strong") if strong is None else strong
    sets = {restart_set(strong, d) for d in diagnoses}
    frozen = {s: frozenset(s) for s in sets}
    kept = [s for s in sets if not any(frozen[s] < frozen[t] for t in sets)]
    return tuple(sorted(kept, key=_size_then_names))


def default_managed(model: Model) -> frozenset[str]:
    """The components a launcher runs by default: those with a ``<launch>``; with none at all,
    every component without a ``type`` (the SAM's software components)."""
    launched = frozenset(
        d.attributes["component"]
        for d in model.declarations_named("launch")
        if d.attributes.get("component") in model.components
    )
    if launched:
        return launched
    return frozenset(name for name, c in model.components.items() if c.type is None)


def plan_repair(
    model: Model,
    diagnoses: Sequence[Sequence[str]],
    history: RepairHistory | None = None,
    *,
    managed: Iterable[str] | None = None,
    policy: RepairPolicy | None = None,
    probabilities: Sequence[float] | None = None,
) -> RepairPlan:
    """Plan the repair of ``diagnoses`` (the seed's ``repair``, Section 6.4; docs/contracts.md section 4).

    ``diagnoses`` are lists of component names (as ``Diagnoser.diagnose``
    returns them); ``[[]]`` (nothing wrong) gives an empty plan.  With a
    ``history``, restart sets it shows as tried are passed over.  ``managed``
    are the components the process control runs (default
    :func:`default_managed`); ``policy`` the model's (default: parsed from it),
    whose ``<action>`` elements repair hardware components.  ``probabilities``
    are the diagnoses' posteriors (aligned with ``diagnoses``), used when the policy
    chooses by probability (step 6 of the module docstring).
    Raises :class:`ModelError` on a dependency cycle and
    :class:`UsageError` when a diagnosis names an unknown component.
    """
    graph = dependency_graph(model)
    check_acyclic(model, graph)
    for d in diagnoses:
        _check_names(model, d, "a diagnosis")
    policy = parse_policy(model) if policy is None else policy
    runs = default_managed(model) if managed is None else frozenset(managed)
    specs = {
        name: spec
        for name, c in model.components.items()
        if name not in runs
        for spec in [policy.action_for(name, c.type)]
        if spec is not None
    }
    repairable = runs | frozenset(specs)
    strong = graph.only("strong")
    findings = tuple(tuple(sorted(d)) for d in diagnoses if not set(d) <= repairable)
    parts = [[n for n in restart_set(strong, d) if n in repairable] for d in diagnoses]
    candidates = restart_candidates(model, [p for p in parts if p], strong) if any(parts) else ()
    if not any(parts) and all(not d for d in diagnoses):
        candidates = restart_candidates(model, diagnoses, strong)  # nothing wrong: the empty set
    tried = history.tried_sets() if history is not None else frozenset()
    untried = [c for c in candidates if frozenset(c) not in tried]
    all_tried = bool(candidates) and not untried
    by_probability = probabilities is not None and policy.choose == "probability" and any(parts)
    if by_probability:
        assert probabilities is not None
        if len(probabilities) != len(diagnoses):
            raise UsageError("probabilities must be aligned with the diagnoses")
        # the restart set of each diagnosis, most probable diagnosis first (ties: the seed's order)
        ranked = sorted(range(len(parts)), key=lambda i: (-probabilities[i], _size_then_names(tuple(parts[i]))))
        seen: list[RestartSet] = []
        for i in ranked:
            own = tuple(sorted(parts[i]))
            if own and own not in seen:
                seen.append(own)
        candidates = tuple(seen)
        untried = [c for c in candidates if frozenset(c) not in tried]
        all_tried = bool(candidates) and not untried
    if untried:
        chosen: RestartSet = untried[0]
    else:
        chosen = tuple(sorted({name for c in candidates for name in c}))
    order = start_order(model, [n for n in chosen if n in runs], graph)
    actions = tuple(  # in dependency order: what others depend on is repaired first
        RepairAction(
            name,
            specs[name].name,
            specs[name].kind,
            specs[name].key,
            specs[name].payload,
            specs[name].timeout,
            specs[name].command,
        )
        for name in start_order(model, [n for n in chosen if n in specs], graph)
    )
    return RepairPlan(
        diagnoses=tuple(tuple(sorted(d)) for d in diagnoses),
        candidates=candidates,
        chosen=chosen,
        start_order=order,
        stop_order=tuple(reversed(order)),
        start_waves=tuple(tuple(w) for w in start_waves(model, order)),
        all_tried=all_tried,
        actions=actions,
        findings=findings,
    )
