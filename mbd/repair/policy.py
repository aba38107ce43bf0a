"""The repair policy a model file declares: restart budgets, stop and start timeouts, safe action.

The seed's repair (Section 6.4) restarts without limit; supervisors people
trust bound it.  Erlang/OTP gives a supervisor a restart *intensity* and
*period* (at most MaxR restarts in MaxT seconds, else it gives up and
escalates); systemd has ``StartLimitBurst``/``StartLimitIntervalSec`` and
``TimeoutStopSec``.  The ``<repair>`` element says the same::

    <repair>
      <budget restarts="3" within-s="60"/>                 <!-- the whole stack -->
      <budget component="MO" restarts="2" within-s="30"/>  <!-- one component -->
      <stop component="MO" timeout-s="2"/>                 <!-- SIGTERM, 2 s, SIGKILL -->
      <stop timeout-s="1"/>                                <!-- every other component -->
      <start component="LASER" ready-timeout-s="20"/>
      <safe-action kind="stop" components="BE MO"/>        <!-- when a budget is spent -->
    </repair>

A stack budget counts repairs (one per plan carried out); a component budget
counts restarts of that component, including the retries of a start that did
not become ready.  A repair that would go over a budget is not carried out:
the executor escalates instead, once, by taking every ``<safe-action>`` in
file order and reporting the component(s) whose budget is spent as failed.
Safe actions: ``kind="stop"`` stops the listed ``components`` in the order
written; ``kind="stop-restart-set"`` stops the components of the repair being
carried out, dependents first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from mbd.errors import MbdError, RepairError
from mbd.models.attributes import Attributes
from mbd.models.model import Declaration, Location, Model

__all__ = ["Budget", "SafeAction", "RepairPolicy", "parse_policy", "SAFE_ACTION_KINDS"]

SAFE_ACTION_KINDS = frozenset({"stop", "stop-restart-set"})


@dataclass(frozen=True)
class Budget:
    """At most ``restarts`` restarts within any ``within`` seconds (OTP's intensity and period).

    ``component`` None is the whole stack's budget (counting repairs).
    """

    restarts: int
    within: float
    component: str | None = None
    location: Location | None = None

    def __post_init__(self) -> None:
        if self.restarts < 0 or not (self.within > 0):
            raise ValueError("a budget needs restarts >= 0 and a positive window")


@dataclass(frozen=True)
class SafeAction:
    """What to do when a budget is spent: ``stop`` the ``components`` or the restart set."""

    kind: str
    components: tuple[str, ...] = ()
    location: Location | None = None

    def __post_init__(self) -> None:
        if self.kind not in SAFE_ACTION_KINDS:
            raise ValueError(f"unknown safe action {self.kind!r}")


@dataclass(frozen=True)
class RepairPolicy:
    """Budgets, timeouts and the safe action; the empty policy has no budgets and no safe action.

    ``stop_timeouts`` and ``ready_timeouts`` are per component; the ``None``
    key holds the default for the others.  A component with neither uses its
    launch description's own timeouts.
    """

    stack_budget: Budget | None = None
    budgets: Mapping[str, Budget] = field(default_factory=dict)
    stop_timeouts: Mapping[str | None, float] = field(default_factory=dict)
    ready_timeouts: Mapping[str | None, float] = field(default_factory=dict)
    safe_actions: tuple[SafeAction, ...] = ()
    location: Location | None = None

    def stop_timeout(self, component: str) -> float | None:
        """The stop timeout for this component, None for the launch description's own."""
        return self.stop_timeouts.get(component, self.stop_timeouts.get(None))

    def ready_timeout(self, component: str, default: float) -> float:
        """The time a start of this component may take to become ready."""
        return self.ready_timeouts.get(component, self.ready_timeouts.get(None, default))


def _attributes(decl: Declaration, model: Model, allowed: set[str]) -> Attributes:
    """The declaration's attributes, checked against ``allowed``; errors are RepairErrors at it."""
    attributes = Attributes(decl.tag, decl.attributes, decl.location, source=model.source, error=RepairError)
    attributes.check_known(allowed)
    return attributes


def _component(attributes: Attributes, model: Model) -> str | None:
    name = attributes.optional("component")
    if name is not None and name not in model.components:
        raise attributes.error(f"{attributes.what} names component {name!r}, which the model does not declare")
    return name


def _duplicate(what: str, key: str | None, decl: Declaration, model: Model) -> MbdError:
    target = f"component {key}" if key is not None else "the whole stack"
    return RepairError.at(f"a second <{decl.tag}> for {target}; {what} may be given once", decl.location, model.source)


def parse_policy(model: Model) -> RepairPolicy:
    """Read and check the model's ``<repair>`` element (and its ``<launch>`` elements).

    No ``<repair>`` gives the empty policy.  Errors are :class:`RepairError`
    with the file and line of the offending element.  The ``<launch>``
    elements are checked too (:func:`mbd.repair.launch.parse_launch_specs`),
    so that ``mbd validate`` reports a bad one.
    """
    from mbd.repair.launch import parse_launch_specs

    parse_launch_specs(model)
    repairs = model.declarations_named("repair")
    if not repairs:
        return RepairPolicy()
    if len(repairs) > 1:
        raise RepairError.at("a model may have one <repair> element; merge them", repairs[1].location, model.source)
    root = repairs[0]
    _attributes(root, model, set())
    stack: Budget | None = None
    budgets: dict[str, Budget] = {}
    stops: dict[str | None, float] = {}
    readies: dict[str | None, float] = {}
    actions: list[SafeAction] = []
    for child in root.children:
        if child.location is None:
            child = Declaration(child.tag, child.attributes, child.children, child.text, root.location)
        if child.children:
            raise RepairError.at(f"<{child.tag}> inside <repair> takes no child elements", child.location, model.source)
        if child.tag == "budget":
            budget = _budget(_attributes(child, model, {"component", "restarts", "within-s"}), model)
            if budget.component in budgets or (budget.component is None and stack is not None):
                raise _duplicate("a budget", budget.component, child, model)
            if budget.component is None:
                stack = budget
            else:
                budgets[budget.component] = budget
        elif child.tag == "stop":
            attributes = _attributes(child, model, {"component", "timeout-s"})
            name = _component(attributes, model)
            if name in stops:
                raise _duplicate("a stop timeout", name, child, model)
            stops[name] = attributes.seconds("timeout-s", allow_zero=True)
        elif child.tag == "start":
            attributes = _attributes(child, model, {"component", "ready-timeout-s"})
            name = _component(attributes, model)
            if name in readies:
                raise _duplicate("a ready timeout", name, child, model)
            readies[name] = attributes.seconds("ready-timeout-s")
        elif child.tag == "safe-action":
            actions.append(_safe_action(_attributes(child, model, {"kind", "components"}), model))
        else:
            raise RepairError.at(
                f"<repair> may hold <budget>, <stop>, <start> and <safe-action>, not <{child.tag}>",
                child.location, model.source,
            )
    return RepairPolicy(stack, budgets, stops, readies, tuple(actions), root.location)


def _budget(attributes: Attributes, model: Model) -> Budget:
    where = attributes.where if isinstance(attributes.where, Location) else None
    return Budget(attributes.integer("restarts", minimum=0), attributes.seconds("within-s"),
                  _component(attributes, model), where)


def _safe_action(attributes: Attributes, model: Model) -> SafeAction:
    kind = attributes.optional("kind") or ""
    if kind not in SAFE_ACTION_KINDS:
        raise attributes.error(f"<safe-action> kind must be one of {', '.join(sorted(SAFE_ACTION_KINDS))}, not {kind!r}")
    names = tuple((attributes.optional("components") or "").split())
    if kind == "stop" and not names:
        raise attributes.error('<safe-action kind="stop"> needs components="..."')
    if kind != "stop" and names:
        raise attributes.error(f'<safe-action kind="{kind}"> takes no components')
    for name in names:
        if name not in model.components:
            raise attributes.error(f"<safe-action> names component {name!r}, which the model does not declare")
    return SafeAction(kind, names, attributes.where if isinstance(attributes.where, Location) else None)
