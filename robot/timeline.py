"""The timing diagram of a supervised run, in the manner of the seed's Figures 6.5 and 6.6.

One row per observation, coloured by its value over time (software observations
green when correct and red when not, hardware predicates blue when true, grey
while unknown), with the injected faults, the diagnoses and the repairs marked
on the time axis.  Drawn with matplotlib (the ``plot`` extra) from what
:class:`robot.demo.Demo` recorded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from mbd.errors import UsageError

__all__ = ["Timeline", "draw_timeline"]

_TRUE, _FALSE, _UNKNOWN = "#3a9a4a", "#d0342c", "#c8c8c8"
_HW_TRUE, _HW_FALSE = "#3b6fb6", "#e8eef7"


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


def _segments(changes: Sequence[tuple[float, bool | None]], end: float) -> list[tuple[float, float, bool | None]]:
    out: list[tuple[float, float, bool | None]] = []
    for (at, value), nxt in zip(changes, list(changes[1:]) + [(end, None)]):
        if nxt[0] > at:
            out.append((at, nxt[0] - at, value))
    return out


def draw_timeline(timeline: Timeline, path: str | os.PathLike[str], title: str = "") -> None:
    """Write the diagram to ``path`` (PNG, SVG or PDF by its suffix), atomically."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UsageError("drawing a timeline needs matplotlib: pip install 'mbd[plot]'") from None
    target = Path(path)
    if target.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise UsageError(f"timeline {str(target)!r}: the file name must end in .png, .svg or .pdf")
    by_atom: dict[str, list[tuple[float, bool | None]]] = {}
    for at, atom, value in sorted(timeline.changes, key=lambda c: c[0]):
        by_atom.setdefault(atom, []).append((at, value))
    software = sorted(a for a in by_atom if a in timeline.software)
    hardware = sorted(a for a in by_atom if a not in timeline.software)
    rows = software + hardware
    height = max(3.0, 0.28 * len(rows) + 1.6)
    figure, axes = plt.subplots(figsize=(12, height))
    for index, atom in enumerate(rows):
        y = len(rows) - 1 - index
        hw = atom in hardware
        for start, width, value in _segments(by_atom[atom], timeline.end):
            if value is None:
                colour = _UNKNOWN
            elif hw:
                colour = _HW_TRUE if value else _HW_FALSE
            else:
                colour = _TRUE if value else _FALSE
            axes.broken_barh([(start, width)], (y - 0.35, 0.7), facecolors=colour, linewidth=0)
    axes.set_yticks(range(len(rows)))
    axes.set_yticklabels(list(reversed(rows)), fontsize=7)
    axes.set_xlim(0, max(timeline.end, 1.0))
    axes.set_xlabel("seconds since the run started")
    top = len(rows) - 0.4
    for fault in timeline.faults:
        axes.axvline(fault["at"], color="black", linestyle="--", linewidth=1)
        axes.text(fault["at"], top, f" {fault['kind']} {fault['target']}", fontsize=7, va="bottom", rotation=0)
    for diagnosis in timeline.diagnoses:
        label = " ".join("{" + ",".join(d) + "}" for d in diagnosis["diagnoses"])
        axes.axvline(diagnosis["at"], color="#7a3fb0", linewidth=1.2)
        axes.text(diagnosis["at"], -0.9, f" AB: {label}", fontsize=7, color="#7a3fb0", va="top")
    for finding in timeline.findings:
        axes.axvline(finding["at"], color="#b07a3f", linewidth=1.2)
    for repair in timeline.repairs:
        axes.axvspan(repair["at"], repair["done_at"], color="#f2c94c", alpha=0.35, linewidth=0)
    axes.set_ylim(-1.6, len(rows) + 0.6)
    axes.set_title(title or "diagnosis and repair", fontsize=10)
    figure.tight_layout()
    temporary = target.with_name(f".{target.name}.tmp{target.suffix}")
    try:
        figure.savefig(temporary, dpi=110)
        os.replace(temporary, target)
    finally:
        plt.close(figure)
        if temporary.exists():
            temporary.unlink()
