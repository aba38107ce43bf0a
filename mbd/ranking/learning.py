"""Priors learnt from the repair history: a component whose repair cured a fault before
becomes more likely to be the culprit next time.

The history (:mod:`mbd.repair.history`) closes a fault episode with ``recovered``
once the system is healthy again; the last attempt of that episode whose outcome is
``repaired`` or ``completed`` is the repair that cured it.  Its restart set ``S``
holds the culprit, but which member was it is unknown: each member gets the credit
``1/|S|`` (a restart set of one component is a full cure of that component).

The rule, in odds: ``odds'(c) = odds(c) * (1 + credit(c))`` with ``credit(c)`` the sum of
``c``'s credits over the history and ``odds(p) = p / (1 - p)``; the learnt prior is
capped at :data:`MAX_LEARNT` (a component is never taken to be more likely faulty than
not).  Components never cured keep their prior: a history only raises priors, it
never lowers one, and the diagnoses' posteriors shift towards the components that
failed before (two full cures triple a component's odds).
"""

from __future__ import annotations

from typing import Iterable, Mapping, Protocol

__all__ = ["MAX_LEARNT", "cure_credits", "learnt_priors"]

#: The largest prior the history can raise a component to.
MAX_LEARNT = 0.5

_CURING = frozenset({"repaired", "completed"})


class _Entry(Protocol):
    """What is read of a history entry (:class:`mbd.repair.history.HistoryEntry`)."""

    @property
    def kind(self) -> str: ...

    @property
    def outcome(self) -> str: ...

    @property
    def restart_set(self) -> tuple[str, ...]: ...


def cure_credits(entries: Iterable[_Entry]) -> dict[str, float]:
    """Each component's credit for the episodes the history shows cured (module docstring)."""
    credits: dict[str, float] = {}
    cure: tuple[str, ...] | None = None
    for entry in entries:
        if entry.kind == "attempt":
            cure = tuple(entry.restart_set) if entry.outcome in _CURING and entry.restart_set else None
        elif entry.kind == "recovered":
            if cure:
                for name in cure:
                    credits[name] = credits.get(name, 0.0) + 1.0 / len(cure)
            cure = None
    return credits


def learnt_priors(priors: Mapping[str, float], entries: Iterable[_Entry]) -> dict[str, float]:
    """``priors`` raised by the cures the history records (module docstring)."""
    credits = cure_credits(entries)
    out = dict(priors)
    for name, credit in credits.items():
        if name not in out:
            continue
        p = out[name]
        odds = p / (1.0 - p) * (1.0 + credit)
        out[name] = min(MAX_LEARNT, odds / (1.0 + odds))
    return out
