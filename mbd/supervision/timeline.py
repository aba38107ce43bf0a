"""The timing diagram of a supervised run, in the manner of the seed's Figures 6.5 and 6.6.

Drawn from the supervisor's events (:mod:`mbd.events`) and nothing
else, so a daemon's log, a demo's log and the live view give the same picture.
One row per observation atom, from its :class:`~mbd.events.Observation`
events: software observations (the theory's, :func:`mbd.health.software_observations`,
as the :class:`~mbd.events.Started` event or the caller says) green while
correct and red while not, hardware and environment predicates (and every atom of a
log that does not say) blue while true, grey while unknown.  On the time axis: the injected faults (dashed, passed in, since a
fault is not something the supervisor sees), detections, diagnoses (purple,
with the diagnoses), the repairs (shaded from the start of the restart to its
end), findings for the planner, escalations and recoveries.

:func:`timeline_data` reduces the events to plain rows, marks and spans (times
in seconds since ``start``); :func:`draw_timeline` draws them as PNG, SVG or
PDF with matplotlib (the ``plot`` extra), or as a self-contained HTML page that
draws the same data with the live view's own script (no matplotlib needed, no
network: the script and the data are inlined).
"""

from __future__ import annotations

import html
import json
import os
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Collection, Sequence

from mbd.errors import UsageError
from mbd.events import (
    Detection,
    Diagnosis,
    Escalation,
    Event,
    Finding,
    NoDiagnosis,
    Observation,
    Plan,
    Recovered,
    Repair,
    RepairStarted,
    Started,
)

__all__ = [
    "Segment",
    "Row",
    "Mark",
    "Span",
    "TimelineData",
    "timeline_data",
    "draw_timeline",
    "timeline_html",
    "static_text",
    "SUFFIXES",
    "MARK_COLOURS",
]

#: The kinds of file :func:`draw_timeline` writes, by suffix.
SUFFIXES = (".png", ".svg", ".pdf", ".html")

_TRUE, _FALSE, _UNKNOWN = "#3a9a4a", "#d0342c", "#c8c8c8"
_HW_TRUE, _HW_FALSE = "#3b6fb6", "#e8eef7"
MARK_COLOURS = {
    "fault": "#000000",
    "detection": "#d08a00",
    "diagnosis": "#7a3fb0",
    "no-diagnosis": "#a00000",
    "finding": "#b07a3f",
    "escalation": "#c00060",
    "recovered": "#2a7a3a",
}
_REPAIR = "#f2c94c"


@dataclass(frozen=True)
class Segment:
    """An atom's value from ``start`` for ``width`` seconds."""

    start: float
    width: float
    value: bool | None


@dataclass(frozen=True)
class Row:
    """One observation atom: ``hardware`` unless it is a software observation of the theory."""

    atom: str
    hardware: bool
    segments: tuple[Segment, ...]


@dataclass(frozen=True)
class Mark:
    """A moment on the time axis: ``kind`` is ``fault``, ``detection``, ``diagnosis``, ..."""

    at: float
    kind: str
    label: str


@dataclass(frozen=True)
class Span:
    """A repair, from the start of its restart to its end (``outcome`` empty while running)."""

    start: float
    end: float
    label: str
    outcome: str


@dataclass(frozen=True)
class TimelineData:
    """What the diagram shows, in seconds since ``origin`` (Unix seconds)."""

    origin: float
    end: float
    rows: tuple[Row, ...]
    marks: tuple[Mark, ...]
    spans: tuple[Span, ...]
    title: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _sets(diagnoses: Sequence[Sequence[str]]) -> str:
    return " ".join("{" + ",".join(d) + "}" for d in diagnoses)


def _segments(changes: Sequence[tuple[float, bool | None]], end: float) -> tuple[Segment, ...]:
    out: list[Segment] = []
    for (at, value), following in zip(changes, list(changes[1:]) + [(end, None)]):
        if following[0] > at:
            out.append(Segment(round(at, 3), round(following[0] - at, 3), value))
    return tuple(out)


def timeline_data(
    events: Sequence[Event],
    *,
    faults: Sequence[tuple[float, str]] = (),
    start: float | None = None,
    end: float | None = None,
    title: str = "",
    software: Collection[str] | None = None,
) -> TimelineData:
    """Rows, marks and spans of the events and faults (times as the events', Unix seconds).

    ``start`` is time zero (default: the earliest event or fault); ``end`` the right
    edge (default: the latest).  Events before ``start`` still set the value an
    atom has at ``start``.  ``software`` names the software observations (from
    :func:`mbd.health.software_observations`); without it, those the last
    :class:`~mbd.events.Started` event names (none in a log that does not say).
    """
    times = [e.at for e in events] + [at for at, _ in faults]
    if not times:
        raise UsageError("there is nothing to draw: no events")
    origin = min(times) if start is None else start
    right = max(times) if end is None else end
    right = max(right, origin)

    def rel(at: float) -> float:
        return round(at - origin, 3)

    by_atom: dict[str, list[tuple[float, bool | None]]] = {}
    marks: list[Mark] = [Mark(rel(at), "fault", label) for at, label in faults]
    spans: list[Span] = []
    open_repairs: dict[str, tuple[float, str]] = {}
    planned: tuple[float, str] | None = None
    for event in sorted(events, key=lambda e: e.at):
        at = max(rel(event.at), 0.0)
        if isinstance(event, Observation):
            by_atom.setdefault(event.atom, []).append((at, event.value))
        elif isinstance(event, Detection):
            false = sorted(a for a, v in event.observations.items() if v is False)
            marks.append(Mark(at, "detection", ", ".join(false)))
        elif isinstance(event, Diagnosis):
            marks.append(Mark(at, "diagnosis", "AB: " + _sets(event.diagnoses)))
        elif isinstance(event, NoDiagnosis):
            marks.append(Mark(at, "no-diagnosis", f"no diagnosis ({event.reason})" if event.reason else "no diagnosis"))
        elif isinstance(event, Plan):
            planned = (at, "restart " + " ".join(event.stop_order or event.chosen))
        elif isinstance(event, RepairStarted):
            open_repairs[event.attempt] = (at, "restart " + " ".join(event.stop_order))
            planned = None
        elif isinstance(event, Repair):
            begun = open_repairs.pop(event.attempt, None)
            if begun is None and event.started_at > 0:
                begun = (max(rel(event.started_at), 0.0), "restart " + " ".join(event.stopped))
            if begun is None and planned is not None:
                begun = planned
            planned = None
            first, label = begun if begun is not None else (at, "restart " + " ".join(event.stopped))
            spans.append(Span(first, max(at, first), label, event.outcome))
        elif isinstance(event, Finding):
            marks.append(Mark(at, "finding", "finding: " + _sets(event.diagnoses)))
        elif isinstance(event, Escalation):
            marks.append(Mark(at, "escalation", f"escalated: {event.component} {event.safe_action}".rstrip()))
        elif isinstance(event, Recovered):
            marks.append(Mark(at, "recovered", "recovered"))
    width = rel(right)
    for first, label in list(open_repairs.values()) + ([planned] if planned is not None else []):
        spans.append(Span(first, max(width, first), label, ""))
    if software is None:
        software = next((e.software for e in sorted(events, key=lambda e: -e.at) if isinstance(e, Started)), ())
    software_rows = sorted(a for a in by_atom if a in software)
    hardware = sorted(a for a in by_atom if a not in software)
    rows = []
    for atom in software_rows + hardware:
        changes = sorted(by_atom[atom], key=lambda c: c[0])
        rows.append(Row(atom, atom in hardware, _segments(changes, width)))
    marks.sort(key=lambda m: m.at)
    return TimelineData(origin, width, tuple(rows), tuple(marks), tuple(spans), title)


def draw_timeline(
    events: Sequence[Event],
    path: str | os.PathLike[str],
    *,
    faults: Sequence[tuple[float, str]] = (),
    start: float | None = None,
    end: float | None = None,
    title: str = "",
    software: Collection[str] | None = None,
) -> None:
    """Write the diagram of ``events`` to ``path``, atomically.

    The kind is the suffix: ``.png``, ``.svg``, ``.pdf`` (matplotlib) or ``.html``
    (a self-contained page).  ``faults`` are ``(Unix seconds, label)`` pairs,
    ``start`` is time zero (default: the first event), ``end`` the right edge,
    ``software`` the software observations (default: those the log's ``started`` event names).
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in SUFFIXES:
        raise UsageError(f"timeline {str(target)!r}: the file name must end in {', '.join(SUFFIXES)}")
    data = timeline_data(events, faults=faults, start=start, end=end, title=title, software=software)
    temporary = target.with_name(f".{target.name}.tmp{target.suffix}")
    try:
        if suffix == ".html":
            temporary.write_text(timeline_html(data), encoding="utf-8")
        else:
            _draw_matplotlib(data, temporary)
        os.replace(temporary, target)
    finally:
        if temporary.exists():
            temporary.unlink()


def _draw_matplotlib(data: TimelineData, path: Path) -> None:
    from mbd.extras import require

    matplotlib = require("matplotlib", "plot", "drawing a timeline as an image (or write .html)")
    matplotlib.use("Agg")
    plt = require("matplotlib.pyplot", "plot", "drawing a timeline as an image (or write .html)")
    rows = data.rows
    height = max(3.0, 0.28 * len(rows) + 1.6)
    figure, axes = plt.subplots(figsize=(12, height))
    try:
        for index, row in enumerate(rows):
            y = len(rows) - 1 - index
            for segment in row.segments:
                if segment.value is None:
                    colour = _UNKNOWN
                elif row.hardware:
                    colour = _HW_TRUE if segment.value else _HW_FALSE
                else:
                    colour = _TRUE if segment.value else _FALSE
                axes.broken_barh([(segment.start, segment.width)], (y - 0.35, 0.7), facecolors=colour, linewidth=0)
        axes.set_yticks(range(len(rows)))
        axes.set_yticklabels([r.atom for r in reversed(rows)], fontsize=7)
        axes.set_xlim(0, max(data.end, 1.0))
        axes.set_xlabel("seconds since the run started")
        top = len(rows) - 0.4
        for span in data.spans:
            axes.axvspan(span.start, span.end, color=_REPAIR, alpha=0.35, linewidth=0)
        for mark in data.marks:
            colour = MARK_COLOURS.get(mark.kind, "#555555")
            if mark.kind == "fault":
                axes.axvline(mark.at, color=colour, linestyle="--", linewidth=1)
                axes.text(mark.at, top, f" {mark.label}", fontsize=7, va="bottom")
            elif mark.kind == "detection":
                axes.axvline(mark.at, color=colour, linestyle=":", linewidth=0.8)
            elif mark.kind == "recovered":
                axes.axvline(mark.at, color=colour, linestyle="-.", linewidth=0.8)
            else:
                axes.axvline(mark.at, color=colour, linewidth=1.2)
                axes.text(mark.at, -0.9, f" {mark.label}", fontsize=7, color=colour, va="top")
        axes.set_ylim(-1.6, len(rows) + 0.6)
        axes.set_title(data.title or "diagnosis and repair", fontsize=10)
        figure.tight_layout()
        figure.savefig(path, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(figure)


def static_text(name: str) -> str:
    """A file of the live view's static assets (package data of :mod:`mbd.web`)."""
    return resources.files("mbd.web").joinpath("static").joinpath(name).read_text(encoding="utf-8")


def timeline_html(data: TimelineData) -> str:
    """A self-contained page drawing ``data`` with the live view's timeline script."""
    payload = json.dumps(data.to_json(), allow_nan=False).replace("</", "<\\/")
    title = html.escape(data.title or "diagnosis and repair")
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{title}</title>\n<style>\n{static_text('timeline.css')}\n</style></head>\n"
        f'<body><h1>{title}</h1>\n<div id="timeline" class="timeline"></div>\n'
        f"<script>\n{static_text('timeline.js')}\n</script>\n"
        f"<script>\nMbdTimeline.draw(document.getElementById('timeline'), {payload});\n</script>\n"
        "</body></html>\n"
    )
