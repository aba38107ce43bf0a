"""The campaign's report: one row per fault and the figures, from the log, the history and the snapshots.

``faults`` (injections), ``recovered`` (rows recovered), ``wrong_restarts``,
``overlapping_repairs``, ``lost_history`` (counts, with the details under
``details``), ``median_seconds`` and ``p95_seconds`` (injection to healthy over the
recovered rows) and ``rows``: ``kind``, ``target``, ``mode``, ``episode``,
``injected_at`` (seconds since the campaign began), ``diagnosis`` (the first
diagnosis after the injection that names the target), ``restarted`` (the episode's
restarts: the process table's new processes and the log's repairs), ``actions`` (the
hardware actions the supervisor took in the episode, ``reset-encoders w: done``),
``findings`` (the diagnoses it reported with nothing to repair), ``recovered``,
``seconds``, ``notes``.

A fault is *recovered* when the event log shows it handled (:func:`mbd.robot.campaign.run.handled_by`),
then the observations agreeing with the model again (a ``recovered`` event after the
last repair, action or clearing of its episode, or a new supervisor's ``started``
after it), the process table after the episode shows every component with its
expected processes and none stopped, and, for a fault of a component's processes,
that component runs new processes.  Its *seconds* run from the injection to that
``recovered`` event (or, for the supervisor's death, to the new supervisor's
``started``).  A budget escalation is reported in the row's notes and is not a recovery.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from rich.console import Console
from rich.table import Table

from mbd.events import Action, Diagnosis, Escalation, Event, Finding, Started
from mbd.repair.history import HistoryEntry
from mbd.robot.campaign.checks import (
    lost_history,
    overlapping_repairs,
    restarts_in_log,
    summary_seconds,
    wrong_restarts,
)
from mbd.robot.campaign.draw import SOFTWARE_KINDS, SUPERVISOR
from mbd.robot.campaign.run import EpisodeRecord, Injection, handled_by, recovery_after
from mbd.robot.campaign.table import ProcessTable, changed

__all__ = ["build_report", "episode_actions", "episode_findings", "print_summary"]


def episode_actions(events: Sequence[Event], since: float, until: float) -> list[str]:
    """The hardware actions taken from ``since`` to ``until``, as ``action component: outcome``."""
    return [
        f"{e.action} {e.component}: {e.outcome}" for e in events if isinstance(e, Action) and since <= e.at <= until
    ]


def episode_findings(events: Sequence[Event], since: float, until: float) -> list[list[list[str]]]:
    """The findings reported from ``since`` to ``until``: each its diagnoses."""
    return [[list(d) for d in e.diagnoses] for e in events if isinstance(e, Finding) and since <= e.at <= until]


def _diagnosis(injection: Injection, events: Sequence[Event], until: float) -> list[list[str]]:
    found = [e for e in events if isinstance(e, Diagnosis) and injection.at <= e.at <= until]
    naming = [e for e in found if any(injection.fault.target in d for d in e.diagnoses)]
    chosen = (naming or found)[:1]
    return [list(d) for d in chosen[0].diagnoses] if chosen else []


def _recovered_at(record: EpisodeRecord, events: Sequence[Event]) -> float | None:
    """When the episode recovered: its ``recovered`` event (:func:`mbd.robot.campaign.run.recovery_after`);
    an episode of supervisor deaths alone needs none (its rows are timed by the new ``started``)."""
    if all(i.fault.kind == SUPERVISOR for i in record.injections):
        return record.injections[-1].at
    event = recovery_after(record.injections, events)
    return None if event is None or event.at > record.ended_at + 1.0 else event.at


def build_report(
    records: Sequence[EpisodeRecord],
    events: Sequence[Event],
    history: Sequence[HistoryEntry],
    table: ProcessTable,
    closure: Mapping[str, frozenset[str]],
    start: float,
    settings: Mapping[str, Any],
) -> dict[str, Any]:
    """The report (see the module docstring)."""
    rows: list[dict[str, Any]] = []
    seconds: list[float] = []
    wrong: list[str] = []
    seen: list[tuple[float, float, frozenset[str]]] = []
    for record in records:
        first = min(i.at for i in record.injections)
        new_processes = changed(record.before, record.after)
        restarted = sorted(new_processes | restarts_in_log(events, first, record.ended_at))
        faulty = [i.fault.target for i in record.injections if i.fault.kind in SOFTWARE_KINDS]
        wrong_here = wrong_restarts(restarted, faulty, closure)
        wrong.extend(f"episode {record.index + 1}: {name}" for name in wrong_here)
        seen.append((record.snapshot_at, record.ended_at, frozenset(new_processes)))
        problems = table.problems(record.after)
        recovered_at = _recovered_at(record, events)
        escalations = [e for e in events if isinstance(e, Escalation) and first <= e.at <= record.ended_at]
        actions = episode_actions(events, first, record.ended_at)
        findings = episode_findings(events, first, record.ended_at)
        for injection in record.injections:
            fault = injection.fault
            notes = list(injection.notes) + list(record.notes) + problems
            if wrong_here:
                notes.append("restarted without a fault: " + ", ".join(wrong_here))
            for escalation in escalations:
                notes.append(f"budget escalation: {escalation.component} ({escalation.safe_action})")
            ok = (
                not record.timed_out
                and handled_by(injection, events) is not None
                and recovered_at is not None
                and not problems
            )
            if fault.kind in SOFTWARE_KINDS and fault.target not in new_processes:
                ok = False
                notes.append(f"{fault.target} runs no new process")
            if fault.kind == SUPERVISOR:
                at = next(
                    (
                        e.at
                        for e in events
                        if isinstance(e, Started) and e.at >= injection.at and e.pid != injection.old_pid
                    ),
                    None,
                )
                took = None if at is None else at - injection.at
                if any(n.startswith("the new supervisor") for n in injection.notes):
                    ok = False
            else:
                took = None if recovered_at is None else recovered_at - injection.at
            if ok and took is not None:
                seconds.append(took)
            rows.append(
                {
                    "episode": record.index + 1,
                    "mode": record.episode.mode,
                    "kind": fault.kind,
                    "target": fault.target,
                    "injected_at": round(injection.at - start, 3),
                    "diagnosis": _diagnosis(injection, events, record.ended_at) if fault.kind != SUPERVISOR else [],
                    "restarted": restarted,
                    "actions": actions,
                    "findings": findings,
                    "recovered": ok,
                    "seconds": None if took is None else round(took, 3),
                    "notes": notes,
                }
            )
    overlaps = overlapping_repairs(events)
    lost = lost_history(events, history, seen)
    median, p95 = summary_seconds(seconds)
    return {
        "faults": len(rows),
        "recovered": sum(1 for r in rows if r["recovered"]),
        "wrong_restarts": len(wrong),
        "overlapping_repairs": len(overlaps),
        "lost_history": len(lost),
        "median_seconds": median,
        "p95_seconds": p95,
        "settings": dict(settings),
        "details": {"wrong_restarts": wrong, "overlapping_repairs": [list(p) for p in overlaps], "lost_history": lost},
        "rows": rows,
    }


def print_summary(report: Mapping[str, Any], console: Console) -> None:
    """The rows as a table, then the figures."""
    table = Table(title="mbd campaign", show_lines=False)
    for name in ("#", "mode", "fault", "diagnosis", "restarted or acted", "ok", "s"):
        table.add_column(name)
    for row in report["rows"]:
        table.add_row(
            str(row["episode"]),
            row["mode"],
            f"{row['kind']} {row['target']}",
            " | ".join("{" + ", ".join(d) + "}" for d in row["diagnosis"]),
            ", ".join(
                row["restarted"]
                + [a.split(":")[0] for a in row.get("actions", [])]
                + ["finding" for _ in row.get("findings", [])]
            ),
            "yes" if row["recovered"] else "[red]NO[/]",
            "" if row["seconds"] is None else f"{row['seconds']:.1f}",
        )
    console.print(table)
    median, p95 = report["median_seconds"], report["p95_seconds"]
    console.print(
        f"faults {report['faults']}, recovered {report['recovered']}, wrong restarts {report['wrong_restarts']}, "
        f"overlapping repairs {report['overlapping_repairs']}, lost history {report['lost_history']}; "
        f"to healthy: median {'-' if median is None else f'{median:.2f}'} s, p95 {'-' if p95 is None else f'{p95:.2f}'} s"
    )
    for key, lines in report["details"].items():
        for line in lines:
            console.print(f"[red]{key}[/]: {line}")
