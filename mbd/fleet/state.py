"""What the fleet view knows of each robot, from its supervisor's keys (pure: no Zenoh, no clock).

Each robot (a namespace, :mod:`mbd.namespace`) is seen through three of its
supervisor's keys (:mod:`mbd.supervision.loop`): the liveliness token
``NAME/robot/supervisor/alive`` (the supervisor's session is up), the status samples
on ``NAME/robot/supervisor/status`` (the verdict of
:func:`mbd.health.assess` with the phase, at least every second) and
the events on ``NAME/robot/supervisor/events`` (diagnoses, repairs, findings).

A robot is ``healthy`` or ``unhealthy`` as its last status says, and ``unknown``
when its token is gone, when no status came yet, or when the last one is older
than ``stale`` seconds: a silent supervisor is never shown healthy (a link cut
between the robot and the base station stops the samples long before Zenoh's
lease drops the token).  :meth:`FleetState.expire` is called with the time now
to let silence count.  Every method returns the robots whose shown record
changed, one :class:`RobotView` each, so that a watcher prints one line per change.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

__all__ = ["RobotView", "FleetState", "HEALTHY", "UNHEALTHY", "UNKNOWN", "DEFAULT_STALE", "FINDINGS_KEPT", "robot_of"]

HEALTHY = "healthy"
UNHEALTHY = "unhealthy"
UNKNOWN = "unknown"
#: Seconds without a status sample after which a robot is shown unknown (three heartbeats).
DEFAULT_STALE = 3.0
#: Findings kept per robot (the newest).
FINDINGS_KEPT = 20


@dataclass(frozen=True)
class RobotView:
    """One robot as the fleet view shows it.

    ``health``: healthy, unhealthy or unknown; ``phase``: the supervisor's
    (monitoring, stabilizing, repairing, ...; ``""`` before its first status);
    ``reason``: why not healthy; ``diagnosis``: the last diagnosis (sets of
    components); ``repairs``: how many repairs ended, ``last_repair`` the outcome
    of the last; ``findings``: the newest findings (each a list of sets);
    ``live``: the supervisor's liveliness token is present; ``live_view``: the URL
    of the robot's own live view when its supervisor serves one.
    """

    robot: str
    health: str = UNKNOWN
    phase: str = ""
    reason: str = "no status yet"
    diagnosis: tuple[tuple[str, ...], ...] = ()
    repairs: int = 0
    last_repair: str = ""
    findings: tuple[tuple[tuple[str, ...], ...], ...] = ()
    live: bool = False
    live_view: str = ""

    def to_json(self, at: float) -> dict[str, Any]:
        """The record as one JSON object, with ``at`` (Unix seconds of the change)."""
        return {
            "robot": self.robot,
            "health": self.health,
            "phase": self.phase,
            "at": at,
            "reason": self.reason,
            "diagnosis": [list(d) for d in self.diagnosis],
            "repairs": self.repairs,
            "last_repair": self.last_repair,
            "findings": [[list(d) for d in f] for f in self.findings],
            "live": self.live,
            "live_view": self.live_view,
        }


@dataclass
class _Robot:
    view: RobotView
    status_at: float | None = None  # when the last status arrived (the watcher's clock)
    status: Mapping[str, Any] = field(default_factory=dict)


def robot_of(key: str, suffix: str) -> str | None:
    """The namespace of ``NAME/<suffix>`` (``r1`` for ``r1/robot/supervisor/status``), else None."""
    head, sep, rest = key.partition("/")
    return head if sep and rest == suffix and head else None


def _sets(value: Any) -> tuple[tuple[str, ...], ...]:
    if not isinstance(value, list):
        return ()
    return tuple(tuple(sorted(str(c) for c in d)) for d in value if isinstance(d, list))


class FleetState:
    """Every robot seen so far and how it is shown; each input returns the changed views."""

    def __init__(self, stale: float = DEFAULT_STALE) -> None:
        if not stale > 0:
            raise ValueError("stale must be positive")
        self.stale = stale
        self._robots: dict[str, _Robot] = {}

    def robots(self) -> list[RobotView]:
        """Every robot's view, by name."""
        return [self._robots[name].view for name in sorted(self._robots)]

    def view(self, robot: str) -> RobotView | None:
        entry = self._robots.get(robot)
        return entry.view if entry is not None else None

    # -- inputs --------------------------------------------------------------------------
    def alive(self, robot: str, present: bool, now: float) -> list[RobotView]:
        """The supervisor's liveliness token appeared (``present``) or went away."""
        entry = self._entry(robot)
        if not present:
            entry.status_at, entry.status = None, {}
        return self._settle(entry, replace(entry.view, live=present), now)

    def status(self, robot: str, payload: bytes | str, now: float) -> list[RobotView]:
        """A status sample (:func:`mbd.supervision.loop.status_json`); a garbled one is ignored."""
        try:
            data = json.loads(payload)
        except (ValueError, UnicodeDecodeError):
            return []
        if not isinstance(data, dict) or not isinstance(data.get("healthy"), bool):
            return []
        entry = self._entry(robot)
        entry.status_at, entry.status = now, data
        view = entry.view
        live_view = data.get("live_view")
        if isinstance(live_view, str) and live_view.startswith("http"):
            view = replace(view, live_view=live_view)
        return self._settle(entry, view, now)

    def event(self, robot: str, payload: bytes | str, now: float) -> list[RobotView]:
        """A supervisor event (:func:`mbd.events.event_to_json`); a garbled one is ignored."""
        try:
            data = json.loads(payload)
        except (ValueError, UnicodeDecodeError):
            return []
        if not isinstance(data, dict):
            return []
        entry = self._entry(robot)
        view = entry.view
        kind = data.get("kind")
        if kind == "diagnosis":
            view = replace(view, diagnosis=_sets(data.get("diagnoses")))
        elif kind == "repair":
            view = replace(view, repairs=view.repairs + 1, last_repair=str(data.get("outcome", "")))
        elif kind == "finding":
            view = replace(view, findings=(view.findings + (_sets(data.get("diagnoses")),))[-FINDINGS_KEPT:])
        elif kind == "stopped":  # the supervisor says it ends: nothing it said holds any more
            entry.status_at, entry.status = None, {}
        return self._settle(entry, view, now)

    def expire(self, now: float) -> list[RobotView]:
        """Robots whose last status is now older than :attr:`stale` become unknown."""
        changed: list[RobotView] = []
        for name in sorted(self._robots):
            entry = self._robots[name]
            changed += self._settle(entry, entry.view, now)
        return changed

    # -- the rule ------------------------------------------------------------------------
    def _entry(self, robot: str) -> _Robot:
        entry = self._robots.get(robot)
        if entry is None:
            entry = self._robots[robot] = _Robot(RobotView(robot))
        return entry

    def shown(self, robot: str, now: float) -> tuple[str, str, str]:
        """``(health, phase, reason)`` of ``robot`` at ``now`` by the rule of the module's docstring."""
        entry = self._robots.get(robot)
        if entry is None:
            return UNKNOWN, "", "never seen"
        return self._health(entry, entry.view.live, now)

    def _health(self, entry: _Robot, live: bool, now: float) -> tuple[str, str, str]:
        phase = str(entry.status.get("phase", "")) if entry.status else ""
        if not live:
            return UNKNOWN, phase, "the supervisor is gone (no liveliness token)"
        if entry.status_at is None:
            return UNKNOWN, phase, "no status yet"
        if now - entry.status_at > self.stale:
            return UNKNOWN, phase, f"the supervisor is silent (no status for {now - entry.status_at:.1f} s)"
        if entry.status.get("healthy"):
            return HEALTHY, phase, ""
        return UNHEALTHY, phase, str(entry.status.get("reason", "")) or "not healthy"

    def _settle(self, entry: _Robot, view: RobotView, now: float) -> list[RobotView]:
        health, phase, reason = self._health(entry, view.live, now)
        new = replace(view, health=health, phase=phase, reason=reason)
        old = entry.view
        if new == old:
            return []
        if health == UNKNOWN == old.health and replace(new, reason=old.reason) == old:
            return []  # only the seconds of silence changed: not a change worth a line
        entry.view = new
        return [new]
