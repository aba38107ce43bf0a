"""One line of text for each supervisor event, as ``mbd supervise`` and ``mbd demo`` print them.

A line says what happened in words: lists of components joined by spaces, never an empty
list (a hardware-only repair stops and starts nothing, so its line names its actions),
never a Python tuple, never an attempt id (the event log and ``--format json`` keep those).
A detection names what went wrong, the false observations (a ``correct(..)`` atom, a
hardware predicate that stopped holding, seed Sections 6.3 and 7.3), and says the true ones
as its circumstances ("while ..."): the drive command, the turning wheels and the motion the
camera sees are true in normal operation, never what was detected.  A detection of true
predicates alone (the drive command seen before the wheels turn) is said as an
inconsistency the supervisor waits on, not as a detection.
Components restarted are in the plan's start order; when readiness made them come up in
another order the line says so.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping, Sequence
from typing import Any

from mbd.events import (
    Acknowledged,
    Action,
    Detection,
    Diagnosis,
    Escalation,
    Event,
    Finding,
    HistoryFailed,
    NoDiagnosis,
    Observation,
    Plan,
    Recovered,
    Repair,
    RepairRefused,
    RepairStarted,
    StackBack,
    StackUnavailable,
    Started,
    Stopped,
)

__all__ = ["describe", "EventLines"]


def _text(value: Any) -> str:
    return str(value.value) if isinstance(value, enum.Enum) else str(value)


def _names(names: Sequence[str]) -> str:
    return " ".join(names)


def _atoms(observations: Mapping[str, bool]) -> str:
    return ", ".join(f"{atom}={str(value).lower()}" for atom, value in observations.items())


def _sets(diagnoses: Sequence[Sequence[str]]) -> str:
    return " or ".join("{" + ", ".join(d) + "}" for d in diagnoses)


def _detection(event: Detection) -> str:
    wrong = {a: v for a, v in event.observations.items() if v is False}
    holding = {a: v for a, v in event.observations.items() if v is not False}
    if not wrong:
        if not holding:
            return "detected: the observations contradict the model"
        return f"inconsistent: {_atoms(holding)} (a diagnosis waits for a stable picture)"
    return f"detected: {_atoms(wrong)}" + (f", while {_atoms(holding)}" if holding else "")


def _plan(event: Plan) -> str:
    parts = [f"stop {_names(event.stop_order)}"] if event.stop_order else []
    parts += [f"start {_names(event.start_order)}"] if event.start_order else []
    parts += [f"{_text(a.get('action', ''))} {a.get('component', '')}" for a in event.actions]
    return "plan" + (" (dry run)" if event.dry_run else "") + ": " + (", ".join(parts) or "nothing to do")


def _repair_started(event: RepairStarted, plan: Plan | None) -> str:
    parts = [f"stopping {_names(event.stop_order)}"] if event.stop_order else []
    parts += [f"starting {_names(event.start_order)}"] if event.start_order else []
    if not parts and plan is not None and plan.actions:
        parts = [", ".join(f"{_text(a.get('action', ''))} {a.get('component', '')}" for a in plan.actions)]
    return "repair started" + (": " + ", then ".join(parts) if parts else "")


def _repair(event: Repair, plan: Plan | None) -> str:
    parts = [f"stopped {_names(event.stopped)}"] if event.stopped else []
    if event.started:
        planned = [c for c in (plan.start_order if plan is not None else ()) if c in event.started]
        in_order = planned == list(event.started)
        parts.append(f"started {_names(event.started)}" + ("" if in_order else " (in the order they became ready)"))
    if event.failed:
        parts.append(f"not started {_names(event.failed)}")
    if not event.stopped and not event.started and plan is not None and plan.actions:
        parts.append(", ".join(f"{_text(a.get('action', ''))} {a.get('component', '')}" for a in plan.actions))
    if event.detail:
        parts.append(event.detail)
    return f"repair {_text(event.outcome)}" + (": " + ", ".join(parts) if parts else "")


def describe(event: Event, plan: Plan | None = None) -> str:
    """One line of text for ``event``; ``plan`` is the plan of the repair under way, if known
    (it names a hardware-only repair's actions and the start order restarts are compared with)."""
    if isinstance(event, Started):
        parts = [f"model {os.path.basename(event.model)}", f"stable window {event.stable}"]
        parts += [f"stack {event.stack}"] if event.stack else []
        parts += ["dry run"] if event.dry_run else []
        parts += [f"escalated: {event.escalated}"] if event.escalated else []
        return "supervisor started: " + ", ".join(parts)
    if isinstance(event, Stopped):
        repair = _text(event.repair)
        return (
            "supervisor stopped"
            + (f": {event.reason}" if event.reason else "")
            + (f" (repair under way: {repair})" if repair not in ("", "none") else "")
        )
    if isinstance(event, Detection):
        return _detection(event)
    if isinstance(event, Observation):
        return f"observation: {event.atom}=" + ("unknown" if event.value is None else str(event.value).lower())
    if isinstance(event, Diagnosis):
        return "diagnosis: " + _sets(event.diagnoses)
    if isinstance(event, Finding):
        return "finding: " + _sets(event.diagnoses) + (f" ({event.detail})" if event.detail else "")
    if isinstance(event, NoDiagnosis):
        return "no diagnosis" + (f": {event.reason}" if event.reason else "")
    if isinstance(event, Plan):
        return _plan(event)
    if isinstance(event, RepairStarted):
        return _repair_started(event, plan)
    if isinstance(event, Action):
        return f"{_text(event.action)} {event.component}: {_text(event.outcome)}" + (
            f" ({event.detail})" if event.detail else ""
        )
    if isinstance(event, Repair):
        return _repair(event, plan)
    if isinstance(event, RepairRefused):
        return f"repair refused ({_names(event.chosen)}): {event.reason}"
    if isinstance(event, Acknowledged):
        return f"acknowledged by {event.by}" + (f": ended {event.detail}" if event.detail else "")
    if isinstance(event, Escalation):
        acted = f" on {_names(event.components_acted)}" if event.components_acted else ""
        return f"escalation: {event.component}'s restart budget is spent; safe action {event.safe_action}{acted}" + (
            f" ({event.detail})" if event.detail else ""
        )
    if isinstance(event, Recovered):
        return "recovered: the observations agree with the model again"
    if isinstance(event, StackUnavailable):
        return "stack unavailable" + (f": {event.detail}" if event.detail else "")
    if isinstance(event, StackBack):
        return f"stack back after {event.seconds:.1f} s silent"
    if isinstance(event, HistoryFailed):
        if not event.detail:
            return "history written again"
        return f"history not written: {event.detail}" + (f" ({event.risk})" if event.risk else "")
    return _generic(event)


def _generic(event: Event) -> str:
    """Any other kind (the active tests): its fields, lists joined, empty ones left out."""
    shown: list[str] = []
    for name, value in event.__dict__.items():
        if name == "at" or value in ("", (), [], {}, None):
            continue
        if isinstance(value, Mapping):
            text = (
                _atoms(value)
                if all(isinstance(v, bool) for v in value.values())
                else ", ".join(f"{k}={_text(v)}" for k, v in value.items())
            )
        elif isinstance(value, (list, tuple)):
            text = (
                " or ".join("{" + ", ".join(map(str, v)) + "}" for v in value)
                if value and isinstance(value[0], (list, tuple))
                else " ".join(_text(v) for v in value)
            )
        elif isinstance(value, float):
            text = f"{value:.4g}"
        else:
            text = _text(value)
        shown.append(f"{name.replace('_', ' ')} {text}")
    return f"{event.KIND.value}: " + ", ".join(shown) if shown else event.KIND.value


class EventLines:
    """Lines for a stream of events: remembers the plan of the repair under way."""

    def __init__(self) -> None:
        self.plan: Plan | None = None

    def line(self, event: Event) -> str:
        if isinstance(event, Plan):
            self.plan = event
        text = describe(event, self.plan)
        if isinstance(event, Repair):
            self.plan = None
        return text
