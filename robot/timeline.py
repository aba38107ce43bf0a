"""The demo's timing diagram: a shim over :mod:`mbd.supervision.timeline`.

:class:`Timeline` is what :class:`mbd.robot.demo.Demo` records (seconds since the run
started); :func:`draw_timeline` turns it into supervisor events and draws them
with :func:`mbd.supervision.timeline.draw_timeline`, so the demo's diagram and
``mbd timeline`` of any event log are one drawing.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from mbd.events import Diagnosis, Event, Finding, Observation, Repair, RepairStarted
from mbd.supervision import timeline as _timeline

__all__ = ["Timeline", "draw_timeline", "timeline_events"]


@dataclass
class Timeline:
    """What a run saw and did, in seconds since the run started."""

    changes: list[tuple[float, str, bool | None]] = field(default_factory=list)
    faults: list[dict[str, Any]] = field(default_factory=list)
    diagnoses: list[dict[str, Any]] = field(default_factory=list)
    repairs: list[dict[str, Any]] = field(default_factory=list)
    findings: list[dict[str, Any]] = field(default_factory=list)
    end: float = 0.0
    #: The software observations (:func:`mbd.health.software_observations`); every other
    #: atom is drawn as a hardware predicate.
    software: frozenset[str] = frozenset()


def timeline_events(timeline: Timeline) -> list[Event]:
    """The record as supervisor events (``at``: seconds since the run started)."""
    events: list[Event] = [Observation(at, atom=atom, value=value) for at, atom, value in timeline.changes]
    events += [Diagnosis(d["at"], diagnoses=d["diagnoses"], seconds=d.get("seconds", 0.0)) for d in timeline.diagnoses]
    for n, r in enumerate(timeline.repairs):
        attempt = f"demo-{n}"
        events.append(
            RepairStarted(
                r["at"],
                attempt=attempt,
                stop_order=tuple(r.get("stopped", ())),
                start_order=tuple(r.get("started", ())),
            )
        )
        events.append(
            Repair(
                r["done_at"],
                attempt=attempt,
                outcome=str(r.get("outcome") or "repaired"),
                stopped=tuple(r.get("stopped", ())),
                started=tuple(r.get("started", ())),
            )
        )
    events += [Finding(f["at"], diagnoses=f["diagnoses"]) for f in timeline.findings]
    return sorted(events, key=lambda e: e.at)


def draw_timeline(timeline: Timeline, path: str | os.PathLike[str], title: str = "") -> None:
    """Write the diagram to ``path`` (PNG, SVG, PDF or HTML by its suffix), atomically."""
    faults = [(float(f["at"]), f"{f['kind']} {f['target']}") for f in timeline.faults]
    _timeline.draw_timeline(
        timeline_events(timeline),
        path,
        faults=faults,
        start=0.0,
        end=max(timeline.end, 1.0),
        title=title,
        software=timeline.software or None,
    )
