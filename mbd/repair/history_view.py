"""What an operator reads of a repair history: the stack's attempts, escalations and acknowledgements.

``mbd history show`` prints it and the supervisor's ``<prefix>/history/show``
query answers it (docs/repair.md, "The operator's acknowledgement").  The stack
is the history's stack in force (:attr:`~mbd.repair.history.RepairHistory.stack`);
its escalation is in force when an ``escalated`` attempt of the stack came after
its newest acknowledgement.
"""

from __future__ import annotations

import time
from typing import Any

from mbd.repair.history import HistoryEntry, RepairHistory

__all__ = ["summary", "escalation_in_force", "summary_text"]


def _stamp(wall: float | None) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(wall)) if wall is not None else "?"


def escalation_in_force(history: RepairHistory) -> HistoryEntry | None:
    """The stack's newest escalated attempt since its newest acknowledgement; None without one."""
    found = None
    for entry in history.since_acknowledged():
        if entry.kind == "attempt" and entry.outcome == "escalated":
            found = entry
    return found


def _entry(entry: HistoryEntry) -> dict[str, Any]:
    data = entry.to_json()
    data["time"] = _stamp(entry.wall)
    return data


def summary(history: RepairHistory, escalated: str = "") -> dict[str, Any]:
    """The stack's record as JSON: ``stack``, ``attempts``, ``escalations``, ``acknowledgements``
    and ``escalated`` (the reason in force, "" none; ``escalated`` given by a running supervisor
    wins over what the file says)."""
    own = history.own_entries()
    attempts = [e for e in own if e.kind == "attempt"]
    if not escalated:
        spent = escalation_in_force(history)
        if spent is not None:
            hint = f"mbd history reset --history {history.path}" if history.path is not None else "acknowledge it"
            escalated = f"{spent.detail}, since {_stamp(spent.wall)}; acknowledge with: {hint}"
    return {
        "stack": history.stack or "",
        "history": str(history.path) if history.path is not None else "",
        "attempts": [_entry(e) for e in attempts],
        "escalations": [_entry(e) for e in attempts if e.outcome == "escalated"],
        "acknowledgements": [_entry(e) for e in own if e.kind == "acknowledged"],
        "escalated": escalated,
    }


def summary_text(data: dict[str, Any]) -> str:
    """The summary as lines of text for a person."""
    lines = [f"history {data['history'] or '(in memory)'}, stack {data['stack'] or '(any)'}"]
    lines.append(f"escalated: {data['escalated']}" if data["escalated"] else "not escalated")
    lines.append(f"{len(data['attempts'])} attempts:")
    for entry in data["attempts"]:
        detail = f" - {entry['detail']}" if entry.get("detail") else ""
        lines.append(f"  {entry['time']} {entry['outcome']}: restart {' '.join(entry['restart_set']) or '-'}{detail}")
    lines.append(f"{len(data['acknowledgements'])} acknowledgements:")
    for entry in data["acknowledgements"]:
        ended = f" (ended: {entry['detail']})" if entry.get("detail") else ""
        lines.append(f"  {entry['time']} by {entry['by'] or '?'}{ended}")
    return "\n".join(lines)
