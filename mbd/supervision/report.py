"""A run's report, read from the supervisor's event log (docs/contracts.md section 5).

The report of ``mbd demo`` is built from the events the supervisor wrote and from
nothing else: the detections, diagnoses, repairs (the processes stopped and started
and the hardware actions taken, seed Section 7.2), findings and the recovery, with
times in seconds since the run started (``start``, Unix seconds).  The faults a
script injected are the one thing the supervisor cannot know; they are passed in.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

from mbd.events import (
    Action,
    Detection,
    Diagnosis,
    Event,
    Finding,
    Recovered,
    Repair,
    RepairStarted,
)

__all__ = ["build_report", "handled"]


def _rel(at: float, start: float) -> float:
    return round(at - start, 3)


def handled(events: Sequence[Event], since: float) -> bool:
    """Whether a fault injected at ``since`` (Unix seconds) was diagnosed and then
    repaired or reported as a finding."""
    diagnosed = any(isinstance(e, Diagnosis) and e.at >= since for e in events)
    acted = any(
        (isinstance(e, Repair) and e.outcome in ("repaired", "completed")) or isinstance(e, Finding)
        for e in events
        if e.at >= since
    )
    return diagnosed and acted


def build_report(
    events: Iterable[Event],
    start: float,
    faults: Sequence[Mapping[str, Any]] = (),
    *,
    healthy: bool = False,
    supervisor: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """The report: ``faults`` carry ``kind``, ``target`` and ``at`` (Unix seconds); detections
    are those from the first fault on, every other kind is the whole run's.  Each repair
    lists the hardware actions taken within it (``actions``: component, action, outcome);
    ``findings`` are the diagnoses with nothing to repair."""
    kept = [e for e in events if e.at >= start]
    first_fault = min((float(f["at"]) for f in faults), default=start)
    # the detections of the faults: passing inconsistencies before the first (a drive command
    # ahead of its wheels) led to no diagnosis and are not the run's
    detections = [
        {"at": _rel(e.at, start), "observations": dict(e.observations)}
        for e in kept
        if isinstance(e, Detection) and e.at >= first_fault
    ]
    diagnoses = [
        {"at": _rel(e.at, start), "diagnoses": [list(d) for d in e.diagnoses], "seconds": e.seconds}
        for e in kept
        if isinstance(e, Diagnosis)
    ]
    repairs: list[dict[str, Any]] = []
    began: float | None = None
    hardware: list[dict[str, Any]] = []  # the hardware actions of the repair under way
    for e in kept:
        if isinstance(e, RepairStarted):
            began = e.at
            hardware = []
        elif isinstance(e, Action):
            hardware.append(
                {"at": _rel(e.at, start), "component": e.component, "action": e.action, "outcome": e.outcome}
            )
        elif isinstance(e, Repair):
            at = e.started_at if e.started_at else (began if began is not None else e.at)
            repairs.append(
                {
                    "at": _rel(at, start),
                    "stopped": list(e.stopped),
                    "started": list(e.started),
                    "actions": hardware,
                    "done_at": _rel(e.done_at or e.at, start),
                    "outcome": e.outcome,
                }
            )
            began = None
            hardware = []
    findings = [
        {"at": _rel(e.at, start), "diagnoses": [list(d) for d in e.diagnoses], "observations": dict(e.observations)}
        for e in kept
        if isinstance(e, Finding)
    ]
    recovered = [e.at for e in kept if isinstance(e, Recovered)]
    shown = [{"kind": f["kind"], "target": f["target"], "at": _rel(float(f["at"]), start)} for f in faults]
    data: dict[str, Any] = {
        "fault": shown[0] if shown else None,
        "faults": shown,
        "detections": detections,
        "diagnoses": diagnoses,
        "repairs": repairs,
        "findings": findings,
        "recovered_at": _rel(recovered[-1], start) if recovered else None,
        "healthy": healthy,
        "supervisor": dict(supervisor or {}),
    }
    return data
