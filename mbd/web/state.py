"""What the live view shows, derived from the supervisor's events and the model alone.

:class:`ViewState` is fed :class:`~mbd.events.Event` objects one at a
time (pure: no threads, no I/O) and keeps

- each component's :class:`ComponentState` and since when: *suspected* once a
  detection puts it in a minimal conflict of the current observations (the
  seed's Section 6.1: a component outside every conflict is not suspected), and
  running again if the observations agree with the model before a diagnosis,
  *diagnosed* when it is in a diagnosis, *restarting* while a repair stops and
  starts it (Section 6.4), *running* again once repaired or recovered,
  *stopped* when a repair could not start it or a safe action stopped it, and
  *escalated* when its restart budget is spent;
- whether repairs are refused (:attr:`ViewState.escalated`: the reason, which
  budget, since when and how to acknowledge, from the supervisor's ``started``
  and ``repair-refused`` events and a stack's escalation; cleared by an
  ``acknowledged`` event);
- each observation's value, since when, and its last :data:`HISTORY_LIMIT` changes;
- the last :data:`EVENT_LIMIT` events, as JSON objects with the components they
  name (for the page's filter) and, for a diagnosis, the explanation of each
  conflict (:mod:`mbd.explain`).

Bounds: :data:`EVENT_LIMIT` events, :data:`HISTORY_LIMIT` changes per observation;
nothing else grows.
"""

from __future__ import annotations

import enum
import json
from collections import deque
from typing import Any, Iterable, Mapping

from mbd.events import (
    Acknowledged,
    Action,
    Detection,
    Diagnosis,
    Escalation,
    Event,
    Observation,
    Recovered,
    Repair,
    RepairRefused,
    RepairStarted,
    Started,
    event_to_json,
)
from mbd.health import software_observations
from mbd.models.model import Model
from mbd.models.observations import Observations
from mbd.search.diagnose import Diagnoser

__all__ = ["ComponentState", "ViewState", "EVENT_LIMIT", "HISTORY_LIMIT", "atom_components"]

#: The most events the view (server and page) holds.
EVENT_LIMIT = 500
#: The most value changes kept per observation (the page's history strip).
HISTORY_LIMIT = 120

_REPAIRED = ("repaired", "completed")


class ComponentState(str, enum.Enum):
    """A component as the page colours it."""

    RUNNING = "running"
    SUSPECTED = "suspected"
    DIAGNOSED = "diagnosed"
    RESTARTING = "restarting"
    STOPPED = "stopped"
    ESCALATED = "escalated"


def atom_components(model: Model) -> dict[str, frozenset[str]]:
    """For each observable atom of a SAM, the components it is about.

    ``correct(e)`` is about the producer of ``e``; ``correct_processes(x)`` about x;
    other atoms name a component as their argument (``obs_move(v)``) where one exists.
    """
    producers: dict[str, set[str]] = {}
    for component in model.components.values():
        for output in component.outputs:
            producers.setdefault(output.connection, set()).add(component.name)
    out: dict[str, frozenset[str]] = {}
    for connection in model.connections:
        out[f"correct({connection})"] = frozenset(producers.get(connection, ()))
    for name in model.components:
        out[f"correct_processes({name})"] = frozenset({name})
    return out


class ViewState:
    """The page's state, built from events (see the module docstring)."""

    def __init__(self, model: Model, *, event_limit: int = EVENT_LIMIT, history_limit: int = HISTORY_LIMIT) -> None:
        self.model = model
        self.diagnoser = Diagnoser(model)
        self.components: dict[str, tuple[ComponentState, float]] = {
            name: (ComponentState.RUNNING, 0.0) for name in model.components
        }
        self.observations: dict[str, tuple[bool | None, float]] = {}
        self.history: dict[str, deque[tuple[float, bool | None]]] = {}
        self.events: deque[dict[str, Any]] = deque(maxlen=event_limit)
        self.history_limit = history_limit
        self.seq = 0
        #: Why repairs are refused ("" when they are not).
        self.escalated = ""
        self._about = atom_components(model)

    # -- feeding -----------------------------------------------------------------------
    def apply(self, event: Event) -> dict[str, Any]:
        """Take one event in; the message the page gets for it."""
        self.seq += 1
        changed = self._transition(event)
        data: dict[str, Any] = json.loads(event_to_json(event))
        data["seq"] = self.seq
        data["components_named"] = sorted(self._named(event))
        if isinstance(event, Diagnosis):
            data["explanation"] = self._explain(event)
        self.events.append(data)
        return {"event": data, "components": {n: self._component_json(n) for n in changed}, "escalated": self.escalated}

    def extend(self, events: Iterable[Event]) -> None:
        for event in events:
            self.apply(event)

    def _named(self, event: Event) -> frozenset[str]:
        if isinstance(event, Observation):
            return self._about.get(event.atom, frozenset(self._argument_components(event.atom)))
        if isinstance(event, Detection):
            named: set[str] = set()
            for atom in event.observations:
                named |= self._about.get(atom, frozenset(self._argument_components(atom)))
            return frozenset(named)
        return event.components()

    def _argument_components(self, atom: str) -> set[str]:
        if "(" in atom and atom.endswith(")"):
            inner = atom[atom.index("(") + 1 : -1]
            return {a.strip() for a in inner.split(",") if a.strip() in self.model.components}
        return set()

    def _set(self, names: Iterable[str], state: ComponentState, at: float, changed: set[str]) -> None:
        for name in names:
            if name in self.components and self.components[name][0] is not state:
                self.components[name] = (state, at)
                changed.add(name)

    def _in(self, *states: ComponentState) -> list[str]:
        return [n for n, (s, _) in self.components.items() if s in states]

    def _transition(self, event: Event) -> set[str]:
        changed: set[str] = set()
        at = event.at
        S = ComponentState
        if isinstance(event, Started):
            self.escalated = event.escalated
            self._set(self.components, S.RUNNING, at, changed)
        elif isinstance(event, RepairRefused):
            self.escalated = event.reason
        elif isinstance(event, Acknowledged):
            self.escalated = ""
        elif isinstance(event, Observation):
            self.observations[event.atom] = (event.value, at)
            strip = self.history.setdefault(event.atom, deque(maxlen=self.history_limit))
            strip.append((at, event.value))
            suspects = self._in(S.SUSPECTED)
            if suspects and self._consistent():  # the inconsistency passed without a diagnosis
                self._set(suspects, S.RUNNING, at, changed)
        elif isinstance(event, Detection):
            conflicted = self._suspects()
            self._set([n for n in conflicted if self.components[n][0] is S.RUNNING], S.SUSPECTED, at, changed)
        elif isinstance(event, Diagnosis):
            members = {c for d in event.diagnoses for c in d}
            self._set([n for n in self._in(S.SUSPECTED) if n not in members], S.RUNNING, at, changed)
            self._set(members, S.DIAGNOSED, at, changed)
        elif isinstance(event, RepairStarted):
            self._set(list(event.stop_order) + list(event.start_order), S.RESTARTING, at, changed)
        elif isinstance(event, Repair):
            if event.outcome == "escalated":
                self._set(event.failed, S.ESCALATED, at, changed)
            else:
                self._set(event.failed, S.STOPPED, at, changed)
            self._set(event.started, S.RUNNING, at, changed)
            if event.outcome not in _REPAIRED:  # what was stopped and not started again
                self._set([n for n in event.stopped if n not in event.started], S.STOPPED, at, changed)
            if event.outcome in _REPAIRED:
                self._set([n for n in event.stopped if n not in event.failed], S.RUNNING, at, changed)
        elif isinstance(event, Action):
            self._set([event.component], S.RUNNING if event.outcome else S.RESTARTING, at, changed)
        elif isinstance(event, Escalation):
            if not event.component:  # the stack's budget: every repair is refused from now on
                self.escalated = self.escalated or event.detail
            self._set([event.component], S.ESCALATED, at, changed)
            self._set([n for n in event.components_acted if n != event.component], S.STOPPED, at, changed)
        elif isinstance(event, Recovered):
            self._set(self._in(S.SUSPECTED, S.DIAGNOSED, S.RESTARTING), S.RUNNING, at, changed)
        return changed

    def _picture(self) -> dict[str, bool]:
        index = self.diagnoser.theory.index
        return {a: v for a, (v, _) in self.observations.items() if v is not None and a in index}

    def _consistent(self) -> bool:
        try:
            return self.diagnoser.consistent(self._picture(), validated=True)
        except Exception:
            return False

    def _suspects(self) -> set[str]:
        """The components in some minimal conflict of the current observations."""
        try:
            result = self.diagnoser.diagnose(self._picture(), validated=True, timeout=0.5)
        except Exception:  # a view never fails on what the supervisor saw
            return set()
        return {c for conflict in result.conflicts for c in conflict}

    def _explain(self, event: Diagnosis) -> list[dict[str, Any]]:
        from mbd.explain import explain_conflict

        observations: Observations = {a: v for a, v in event.observations.items() if a in self.diagnoser.theory.index}
        out = []
        for conflict in event.conflicts:
            try:
                explained = explain_conflict(self.diagnoser, list(conflict), observations, self.model)
            except Exception:
                continue
            out.append({"components": list(explained.components), "summary": explained.summary})
        return out

    # -- reading -------------------------------------------------------------------------
    def _component_json(self, name: str) -> dict[str, Any]:
        state, since = self.components[name]
        return {"state": state.value, "since": since}

    def snapshot(self) -> dict[str, Any]:
        """Everything the page needs to draw itself from scratch."""
        return {
            "seq": self.seq,
            "model": self.model.name,
            "software": sorted(software_observations(self.diagnoser.theory)),
            "components": {n: self._component_json(n) for n in self.components},
            "observations": {
                a: {
                    "value": v,
                    "since": since,
                    "history": [list(h) for h in self.history.get(a, ())],
                    "components": sorted(self._about.get(a, frozenset(self._argument_components(a)))),
                }
                for a, (v, since) in sorted(self.observations.items())
            },
            "events": list(self.events),
            "escalated": self.escalated,
            "limits": {"events": self.events.maxlen, "history": self.history_limit},
        }

    def state_of(self, name: str) -> ComponentState:
        return self.components[name][0]

    def values(self) -> Mapping[str, bool | None]:
        return {a: v for a, (v, _) in self.observations.items()}
