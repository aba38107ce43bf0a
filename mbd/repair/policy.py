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
      <action type="encoder" name="reset-encoders" kind="query" key="robot/motion/reset_encoders"/>
      <action type="motor" name="safe-stop" kind="safe-stop"/>
      <choose by="probability"/>                           <!-- or by="seed", the default -->
    </repair>

A stack budget counts repairs (one per plan carried out); a component budget
counts restarts of that component, including the retries of a start that did
not become ready.  A repair that would go over a budget is not carried out:
the executor escalates instead, once, by taking every ``<safe-action>`` in
file order and reporting the component(s) whose budget is spent as failed.
Safe actions: ``kind="stop"`` stops the listed ``components`` in the order
written; ``kind="stop-restart-set"`` stops the components of the repair being
carried out, dependents first.

``<action>`` is the repair of a hardware component, which has no process to
restart (seed Section 7.2: "the encoder circuit is reset"): for every component
of a ``type`` (or one ``component``), ``kind="query"`` sends a Zenoh query to
``key`` with the JSON ``payload`` and succeeds when the answer is
``{"ok": true}``; ``kind="safe-stop"`` takes the safe actions (a dead motor
brings the robot to a safe stop).

``<choose by="probability"/>`` makes the planner prefer the restart set most likely to
repair the fault, from the diagnoses' posteriors (:mod:`mbd.ranking`; see
:func:`mbd.repair.planner.plan_repair`); ``by="seed"`` (the default) keeps the seed's
choice, the largest untried restart set.

A model without ``<repair>`` gets :data:`DEFAULT_POLICY`: every component has
the budget :data:`DEFAULT_BUDGET` (3 restarts within 300 s), and a spent budget
stops the restart set, so a component that crashes at start every time is
given up after three restarts instead of being restarted forever.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Mapping

from mbd.errors import RepairError
from mbd.models.attributes import Attributes
from mbd.models.model import Declaration, Location, Model

__all__ = [
    "ACTION_KINDS",
    "ActionSpec",
    "Budget",
    "DEFAULT_BUDGET",
    "DEFAULT_POLICY",
    "SafeAction",
    "RepairPolicy",
    "parse_policy",
    "SAFE_ACTION_KINDS",
    "CHOOSE_BY",
]

SAFE_ACTION_KINDS = frozenset({"stop", "stop-restart-set"})
#: How the planner chooses among restart sets: the seed's order, or by probability.
CHOOSE_BY = ("seed", "probability")
#: What an ``<action>`` does: ask a Zenoh queryable, run a command, or take the safe actions.
ACTION_KINDS = frozenset({"query", "command", "safe-stop"})
#: Wait for an action's answer when ``timeout-s`` is not given.
DEFAULT_ACTION_TIMEOUT = 5.0
_KEY = re.compile(r"[A-Za-z0-9_@.\-]+(/[A-Za-z0-9_@.\-]+)*")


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
class ActionSpec:
    """A hardware repair action: for the components of ``type`` (or the one ``component``).

    ``kind`` ``query``: a Zenoh query to ``key`` with ``payload`` (JSON text),
    answered ``{"ok": true}`` within ``timeout`` seconds; ``command``: run
    ``command`` (split like a shell line, no shell), done when it exits 0 within
    ``timeout``; ``safe-stop``: the policy's safe actions.  ``name`` is what the plan
    and the events call it.
    """

    name: str
    kind: str
    type: str | None = None
    component: str | None = None
    key: str = ""
    payload: str = "{}"
    timeout: float = DEFAULT_ACTION_TIMEOUT
    location: Location | None = None
    command: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ACTION_KINDS:
            raise ValueError(f"unknown action kind {self.kind!r}")
        if (self.type is None) == (self.component is None):
            raise ValueError("an action is for a type or for a component")

    def applies_to(self, component: str, type_: str | None) -> bool:
        return self.component == component or (self.type is not None and self.type == type_)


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
    actions: tuple[ActionSpec, ...] = ()
    default_budget: Budget | None = None
    #: ``<choose by="...">``: ``seed`` (the largest untried restart set) or ``probability``.
    choose: str = "seed"

    def budget(self, component: str) -> Budget | None:
        """The component's restart budget: its own, else the default (None: no budget)."""
        own = self.budgets.get(component)
        if own is not None:
            return own
        if self.default_budget is None:
            return None
        return Budget(self.default_budget.restarts, self.default_budget.within, component)

    def action_for(self, component: str, type_: str | None) -> ActionSpec | None:
        """The hardware action for this component (by name first, then by type), if the policy has one."""
        for spec in self.actions:
            if spec.component == component:
                return spec
        for spec in self.actions:
            if spec.type is not None and spec.type == type_:
                return spec
        return None

    def stop_timeout(self, component: str) -> float | None:
        """The stop timeout for this component, None for the launch description's own."""
        return self.stop_timeouts.get(component, self.stop_timeouts.get(None))

    def ready_timeout(self, component: str, default: float) -> float:
        """The time a start of this component may take to become ready."""
        return self.ready_timeouts.get(component, self.ready_timeouts.get(None, default))


#: The budget of every component of a model without ``<repair>``.
DEFAULT_BUDGET = Budget(3, 300.0)
#: The policy of a model without ``<repair>``.
DEFAULT_POLICY = RepairPolicy(default_budget=DEFAULT_BUDGET, safe_actions=(SafeAction("stop-restart-set"),))


def _error(message: str, location: Location | None, model: Model) -> RepairError:
    return RepairError.at(message, location, model.source)


def _attributes(decl: Declaration, model: Model) -> Attributes:
    """The declaration's attributes, read by :mod:`mbd.models.attributes`; errors are RepairErrors at it."""
    return Attributes(decl.tag, decl.attributes, decl.location, source=model.source, error=RepairError)


def _check_attributes(decl: Declaration, allowed: set[str], model: Model) -> None:
    _attributes(decl, model).check_known(allowed)


def _seconds(decl: Declaration, name: str, model: Model, allow_zero: bool = False) -> float:
    return _attributes(decl, model).seconds(name, allow_zero=allow_zero)


def _component(decl: Declaration, model: Model) -> str | None:
    name = _attributes(decl, model).optional("component")
    if name is not None and name not in model.components:
        raise _error(f"<{decl.tag}> names component {name!r}, which the model does not declare", decl.location, model)
    return name


def _duplicate(what: str, key: str | None, decl: Declaration, model: Model) -> RepairError:
    target = f"component {key}" if key is not None else "the whole stack"
    return _error(f"a second <{decl.tag}> for {target}; {what} may be given once", decl.location, model)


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
        return DEFAULT_POLICY
    if len(repairs) > 1:
        raise _error("a model may have one <repair> element; merge them", repairs[1].location, model)
    root = repairs[0]
    _check_attributes(root, set(), model)
    stack: Budget | None = None
    budgets: dict[str, Budget] = {}
    stops: dict[str | None, float] = {}
    readies: dict[str | None, float] = {}
    actions: list[SafeAction] = []
    hardware: list[ActionSpec] = []
    choose: str | None = None
    for child in root.children:
        if child.location is None:
            child = Declaration(child.tag, child.attributes, child.children, child.text, root.location)
        if child.children:
            raise _error(f"<{child.tag}> inside <repair> takes no child elements", child.location, model)
        if child.tag == "budget":
            _check_attributes(child, {"component", "restarts", "within-s"}, model)
            name = _component(child, model)
            restarts = _attributes(child, model).integer("restarts", minimum=0)
            budget = Budget(restarts, _seconds(child, "within-s", model), name, child.location)
            if name is None:
                if stack is not None:
                    raise _duplicate("a budget", None, child, model)
                stack = budget
            else:
                if name in budgets:
                    raise _duplicate("a budget", name, child, model)
                budgets[name] = budget
        elif child.tag == "stop":
            _check_attributes(child, {"component", "timeout-s"}, model)
            name = _component(child, model)
            if name in stops:
                raise _duplicate("a stop timeout", name, child, model)
            stops[name] = _seconds(child, "timeout-s", model, allow_zero=True)
        elif child.tag == "start":
            _check_attributes(child, {"component", "ready-timeout-s"}, model)
            name = _component(child, model)
            if name in readies:
                raise _duplicate("a ready timeout", name, child, model)
            readies[name] = _seconds(child, "ready-timeout-s", model)
        elif child.tag == "safe-action":
            actions.append(_safe_action(child, model))
        elif child.tag == "action":
            hardware.append(_action(child, model, hardware))
        elif child.tag == "choose":
            if choose is not None:
                raise _error("a second <choose>; the choice may be given once", child.location, model)
            choose = _choose(child, model)
        else:
            raise _error(
                f"<repair> may hold <budget>, <stop>, <start>, <safe-action>, <action> and <choose>, not <{child.tag}>",
                child.location,
                model,
            )
    for spec in hardware:
        if spec.kind == "safe-stop" and not actions:
            raise _error('<action kind="safe-stop"> needs a <safe-action> in <repair>', spec.location, model)
    return RepairPolicy(
        stack, budgets, stops, readies, tuple(actions), root.location, tuple(hardware), choose=choose or "seed"
    )


def _safe_action(child: Declaration, model: Model) -> SafeAction:
    """A ``<safe-action>``: its kind, and the components it stops (kind ``stop`` only)."""
    _check_attributes(child, {"kind", "components"}, model)
    kind = child.attributes.get("kind", "")
    if kind not in SAFE_ACTION_KINDS:
        raise _error(
            f"<safe-action> kind must be one of {', '.join(sorted(SAFE_ACTION_KINDS))}, not {kind!r}",
            child.location,
            model,
        )
    names = tuple(child.attributes.get("components", "").split())
    if kind == "stop" and not names:
        raise _error('<safe-action kind="stop"> needs components="..."', child.location, model)
    if kind != "stop" and names:
        raise _error(f'<safe-action kind="{kind}"> takes no components', child.location, model)
    for name in names:
        if name not in model.components:
            raise _error(
                f"<safe-action> names component {name!r}, which the model does not declare",
                child.location,
                model,
            )
    return SafeAction(kind, names, child.location)


def _choose(child: Declaration, model: Model) -> str:
    """A ``<choose by="...">``: which diagnosis a repair follows (:data:`CHOOSE_BY`)."""
    _check_attributes(child, {"by"}, model)
    choose = _attributes(child, model).required("by")
    if choose not in CHOOSE_BY:
        raise _error(f"<choose> by must be one of {', '.join(CHOOSE_BY)}, not {choose[:80]!r}", child.location, model)
    return choose


def _action(decl: Declaration, model: Model, known: list[ActionSpec]) -> ActionSpec:
    _check_attributes(decl, {"component", "type", "name", "kind", "key", "payload", "timeout-s", "command"}, model)
    component = _component(decl, model)
    type_ = decl.attributes.get("type")
    if (component is None) == (type_ is None):
        raise _error("<action> needs a component or a type attribute (one of them)", decl.location, model)
    if type_ is not None and not any(c.type == type_ for c in model.components.values()):
        raise _error(f"<action> names type {type_[:80]!r}, which no component of the model has", decl.location, model)
    kind = decl.attributes.get("kind", "")
    if kind not in ACTION_KINDS:
        raise _error(
            f"<action> kind must be one of {', '.join(sorted(ACTION_KINDS))}, not {kind[:80]!r}", decl.location, model
        )
    key = decl.attributes.get("key", "")
    payload = decl.attributes.get("payload", "{}")
    if kind == "query":
        if not _KEY.fullmatch(key) or len(key) > 200:
            raise _error(f'<action kind="query"> needs a Zenoh key (key="a/b"), not {key[:80]!r}', decl.location, model)
        try:
            parsed = json.loads(payload)
        except (ValueError, RecursionError):
            parsed = None
        if not isinstance(parsed, dict) or len(payload) > 4096:
            raise _error(f"<action> payload must be a JSON object, not {payload[:80]!r}", decl.location, model)
    elif "key" in decl.attributes or "payload" in decl.attributes:
        raise _error(f'<action kind="{kind}"> takes no key or payload', decl.location, model)
    command = decl.attributes.get("command", "")
    if kind == "command":
        import shlex

        try:
            words = shlex.split(command)
        except ValueError as bad:
            raise _error(f"<action> command cannot be split: {bad}", decl.location, model) from None
        if not words or len(command) > 4096:
            raise _error('<action kind="command"> needs command="program arguments..."', decl.location, model)
    elif command:
        raise _error(f'<action kind="{kind}"> takes no command', decl.location, model)
    timeout = _seconds(decl, "timeout-s", model) if "timeout-s" in decl.attributes else DEFAULT_ACTION_TIMEOUT
    name = decl.attributes.get("name", kind)
    if not name.strip() or len(name) > 80:
        raise _error(f"<action> name must be a short word, not {name[:80]!r}", decl.location, model)
    for other in known:
        if (other.component, other.type) == (component, type_):
            target = f"component {component}" if component else f"type {type_}"
            raise _error(f"a second <action> for {target}; an action may be given once", decl.location, model)
    return ActionSpec(name, kind, type_, component, key, payload, timeout, decl.location, command)
