"""The campaign's figures, computed from what the supervisor wrote and what the processes did.

Nothing here asks the supervisor: every figure is read from its event log file
(:mod:`mbd.events`), its repair history file (:mod:`mbd.repair.history`)
and snapshots of the process table (:mod:`mbd.robot.campaign.table`).

- A *wrong restart* is a restart of a component that was not faulty and does not
  depend, strongly and through any chain, on a faulty one (seed Section 6.4,
  Corollary 5: restarting a component requires restarting exactly what strongly
  depends on it).  The closure is read from the model's dependency graph
  (:func:`mbd.models.dependencies.dependency_graph`).
- Two repairs *overlap* when their intervals in the event log meet: an attempt runs
  from its first ``repair-started`` to the ``repair`` event of the same attempt id
  (an attempt a dead supervisor left open and its successor completed is one
  interval); an attempt never ended runs to the next supervisor's ``started`` event
  (the death ended it) or to the end of the log.
- A repair is *lost* from the history when the event log shows it (a
  ``repair-started`` or a ``repair`` with an attempt id) without the history's
  ``begin`` or ``attempt`` line of that id, or when the process table shows a
  component restarted while the history holds no attempt restarting it.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

from mbd.events import Event, Repair, RepairStarted, Started
from mbd.models.dependencies import dependency_graph
from mbd.models.model import Model
from mbd.repair.history import HistoryEntry

__all__ = [
    "Interval",
    "allowed_restarts",
    "lost_history",
    "overlapping_repairs",
    "percentile",
    "repair_intervals",
    "restarts_in_log",
    "strong_closure",
    "summary_seconds",
    "wrong_restarts",
]


def strong_closure(model: Model) -> dict[str, frozenset[str]]:
    """Each component with everything that strongly depends on it, through any chain."""
    graph = dependency_graph(model, strength="strong")
    return {c: frozenset(graph.descendants(c)) | {c} for c in graph}


def allowed_restarts(faulty: Iterable[str], closure: Mapping[str, frozenset[str]]) -> frozenset[str]:
    """What a repair of ``faulty`` may restart: the faulty components and their strong dependents."""
    allowed: set[str] = set()
    for name in faulty:
        allowed |= closure.get(name, frozenset({name}))
    return frozenset(allowed)


def wrong_restarts(restarted: Iterable[str], faulty: Iterable[str], closure: Mapping[str, frozenset[str]]) -> list[str]:
    """The restarted components no fault of ``faulty`` accounts for, sorted."""
    return sorted(set(restarted) - allowed_restarts(faulty, closure))


@dataclass(frozen=True)
class Interval:
    """One repair attempt's time in the event log (Unix seconds); ``ended``: a ``repair`` event closed it."""

    attempt: str
    start: float
    end: float
    ended: bool


def repair_intervals(events: Sequence[Event]) -> list[Interval]:
    """Every repair attempt of the log as an interval, ordered by start."""
    starts: dict[str, float] = {}
    ends: dict[str, float] = {}
    anonymous: list[Interval] = []
    for event in events:
        if isinstance(event, RepairStarted):
            starts.setdefault(event.attempt, event.at)
        elif isinstance(event, Repair):
            begun = event.started_at or event.at
            done = event.done_at or event.at
            if not event.attempt:
                anonymous.append(Interval("", begun, done, True))
                continue
            starts[event.attempt] = min(starts.get(event.attempt, begun), begun)
            ends[event.attempt] = max(ends.get(event.attempt, done), done)
    births = sorted(e.at for e in events if isinstance(e, Started))
    last = max((e.at for e in events), default=0.0)
    intervals = list(anonymous)
    for attempt, start in starts.items():
        if attempt in ends:
            intervals.append(Interval(attempt, start, ends[attempt], True))
        else:
            later = [b for b in births if b > start]
            intervals.append(Interval(attempt, start, later[0] if later else last, False))
    return sorted(intervals, key=lambda i: (i.start, i.end, i.attempt))


def overlapping_repairs(events: Sequence[Event]) -> list[tuple[str, str]]:
    """The pairs of attempts whose intervals overlap (two repairs at once)."""
    intervals = repair_intervals(events)
    pairs: list[tuple[str, str]] = []
    for i, first in enumerate(intervals):
        for second in intervals[i + 1 :]:
            if second.start >= first.end:
                break
            pairs.append((first.attempt, second.attempt))
    return pairs


def restarts_in_log(events: Sequence[Event], since: float, until: float) -> set[str]:
    """The components the log's repairs between ``since`` and ``until`` started (or stopped)."""
    restarted: set[str] = set()
    for event in events:
        if isinstance(event, Repair) and since <= (event.started_at or event.at) <= until:
            restarted |= set(event.started) | set(event.stopped)
    return restarted


def _restarts(entry: HistoryEntry) -> set[str]:
    return (
        set(entry.restart_set)
        | set(entry.start_order)
        | set(entry.stop_order)
        | set(entry.started)
        | set(entry.stopped)
    )


def lost_history(
    events: Sequence[Event],
    entries: Sequence[HistoryEntry],
    seen_restarts: Sequence[tuple[float, float, frozenset[str]]] = (),
    slack: float = 1.0,
) -> list[str]:
    """What the history is missing, one line each.

    ``seen_restarts``: ``(from, to, components)``: the process table showed these
    components with new processes between the two times (Unix seconds)."""
    begun = {e.attempt for e in entries if e.kind == "begin"}
    ended = {e.attempt: e for e in entries if e.kind == "attempt"}
    lost: list[str] = []
    for event in events:
        if (
            isinstance(event, RepairStarted)
            and event.attempt
            and event.attempt not in begun
            and event.attempt not in ended
        ):
            lost.append(f"repair {event.attempt} started at {event.at:.3f}: no begin in the history")
        elif isinstance(event, Repair) and event.attempt and event.attempt not in ended:
            lost.append(f"repair {event.attempt} ended {event.outcome} at {event.at:.3f}: no attempt in the history")
    for since, until, components in seen_restarts:
        covering: set[str] = set()
        for entry in entries:
            if (
                entry.kind in ("begin", "attempt")
                and entry.wall is not None
                and since - slack <= entry.wall <= until + slack
            ):
                covering |= _restarts(entry)
        for name in sorted(components - covering):
            lost.append(f"{name} restarted between {since:.3f} and {until:.3f}: no attempt in the history restarts it")
    return lost


def percentile(values: Sequence[float], q: float) -> float | None:
    """The ``q`` quantile (0..1) by the nearest-rank method; None for no values."""
    ordered = sorted(v for v in values if not math.isnan(v))
    if not ordered:
        return None
    rank = max(1, math.ceil(q * len(ordered)))
    return ordered[rank - 1]


def summary_seconds(values: Sequence[float]) -> tuple[float | None, float | None]:
    """The median and the 95th percentile (nearest rank) of ``values``."""
    kept = [v for v in values if not math.isnan(v)]
    if not kept:
        return None, None
    return round(statistics.median(kept), 3), round(percentile(kept, 0.95) or 0.0, 3)
