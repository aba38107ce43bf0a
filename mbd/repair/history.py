"""The persistent history of repairs tried, so a supervisor restart does not repeat one blindly.

The seed (end of Section 6.4) notes that ``repair`` may keep trying the same
correcting action without success, and that "storing informations about former
actions ... avoids to take the same actions twice".  This module stores them.

The file is JSON::

    {"format": 1,
     "entries": [
       {"kind": "attempt", "restart_set": ["BE", "MO"], "at": 12.5,
        "wall": 1765584000.1, "outcome": "repaired", "detail": ""},
       {"kind": "recovered", "at": 20.0, "wall": 1765584007.6}
     ]}

A person may also write the short form, a list of restart sets tried:
``[["BE", "MO"], ["WM"]]`` (each an attempt that failed).

``kind="attempt"`` records one repair (``outcome``: ``repaired`` when every
component came back up, ``failed`` when one did not, ``escalated`` when a budget
was spent and the safe action taken).  ``kind="recovered"`` is written by the
supervisor once the monitoring confirms the system is healthy again: it closes
the episode, and attempts before it no longer count as tried, so the same fault
next week is repaired the same way again.  ``at`` is the caller's clock,
``wall`` the wall clock (for people reading the file).

Every change rewrites the file atomically (a temporary file in the same folder,
flushed and fsynced, then renamed over the old one, then the folder fsynced), so
a crash leaves either the old or the new history, never half of one.  Temporary
files a crash left behind are ignored, and removed by a later write once
they are a minute old.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from mbd.errors import RepairError
from mbd.formats import strict_json
from mbd.formats.input_file import read_input_text

__all__ = ["HistoryEntry", "RepairHistory", "atomic_write_text"]

FORMAT = 1
OUTCOMES = frozenset({"repaired", "failed", "escalated"})
#: Temporary files older than this are left-overs of a crash and are removed.
STALE_SECONDS = 60.0


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: temp file, flush, fsync, rename, fsync the folder."""
    folder = path.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without folder fds
        return
    try:
        os.fsync(dir_fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(dir_fd)


@dataclass(frozen=True)
class HistoryEntry:
    """One line of the history: a repair attempt or the end of an episode."""

    kind: str  # "attempt" or "recovered"
    at: float
    restart_set: tuple[str, ...] = ()
    outcome: str = ""
    detail: str = ""
    wall: float | None = None

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"kind": self.kind, "at": self.at, "wall": self.wall}
        if self.kind == "attempt":
            data.update(restart_set=list(self.restart_set), outcome=self.outcome, detail=self.detail)
        return data


def _entry_from_json(raw: Any, source: str, index: int) -> HistoryEntry:
    where = f"entry {index + 1}"
    if not isinstance(raw, dict):
        raise RepairError(f"history {where} is not an object", source)
    kind = raw.get("kind", "attempt")
    at = raw.get("at", 0.0)
    if not isinstance(at, (int, float)) or isinstance(at, bool):
        raise RepairError(f"history {where}: 'at' must be a number, not {at!r}", source)
    wall = raw.get("wall")
    if wall is not None and (not isinstance(wall, (int, float)) or isinstance(wall, bool)):
        raise RepairError(f"history {where}: 'wall' must be a number, not {wall!r}", source)
    if kind == "recovered":
        return HistoryEntry("recovered", float(at), wall=None if wall is None else float(wall))
    if kind != "attempt":
        raise RepairError(f"history {where}: unknown kind {kind!r} (attempt or recovered)", source)
    names = raw.get("restart_set")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise RepairError(f"history {where}: 'restart_set' must be a list of component names", source)
    outcome = raw.get("outcome", "failed")
    if outcome not in OUTCOMES:
        raise RepairError(
            f"history {where}: unknown outcome {outcome!r} (one of {', '.join(sorted(OUTCOMES))})", source
        )
    detail = raw.get("detail", "")
    return HistoryEntry(
        "attempt",
        float(at),
        tuple(sorted(set(names))),
        outcome,
        str(detail),
        None if wall is None else float(wall),
    )


class RepairHistory:
    """The repairs tried, kept in memory and (with a ``path``) in a JSON file.

    ``RepairHistory(path)`` reads the file if it exists (a missing file is an
    empty history).  A file that is not a history raises :class:`RepairError`
    naming it.  Thread-safe: the executor may record from one thread while the
    supervisor reads from another.
    """

    def __init__(self, path: str | os.PathLike[str] | None = None) -> None:
        self.path = Path(path) if path is not None else None
        self._lock = threading.Lock()
        self._entries: list[HistoryEntry] = []
        if self.path is not None and os.path.lexists(self.path):
            self._entries = self._read(self.path)

    @staticmethod
    def _read(path: Path) -> list[HistoryEntry]:
        source = str(path)
        text = read_input_text(path, "a repair history", RepairError)
        if not text.strip():
            return []
        data = strict_json.loads(text, source, RepairError)
        if isinstance(data, list):  # the short form a person writes: restart sets tried
            data = {"entries": [{"restart_set": item} if isinstance(item, list) else item for item in data]}
        if not isinstance(data, dict) or not isinstance(data.get("entries"), list):
            raise RepairError("history must be an object with a list 'entries' (or a list of restart sets)", source)
        if data.get("format", FORMAT) != FORMAT:
            raise RepairError(f"history format {data.get('format')!r} is not supported (expected {FORMAT})", source)
        return [_entry_from_json(raw, source, i) for i, raw in enumerate(data["entries"])]

    # -- reading -------------------------------------------------------------

    @property
    def entries(self) -> tuple[HistoryEntry, ...]:
        """Every entry, oldest first."""
        with self._lock:
            return tuple(self._entries)

    def attempts(self) -> tuple[HistoryEntry, ...]:
        """The repair attempts of the current episode (since the last ``recovered`` entry)."""
        with self._lock:
            current: list[HistoryEntry] = []
            for entry in self._entries:
                if entry.kind == "recovered":
                    current = []
                else:
                    current.append(entry)
            return tuple(current)

    def tried_sets(self) -> frozenset[frozenset[str]]:
        """The restart sets tried in the current episode."""
        return frozenset(frozenset(e.restart_set) for e in self.attempts())

    def was_tried(self, restart_set: Iterable[str]) -> bool:
        """Whether this restart set was tried in the current episode."""
        return frozenset(restart_set) in self.tried_sets()

    # -- writing -------------------------------------------------------------

    def record(
        self, restart_set: Iterable[str], at: float, outcome: str, detail: str = "", wall: float | None = None
    ) -> HistoryEntry:
        """Append a repair attempt and save.  ``wall`` is the wall time of ``at`` (default: now)."""
        if outcome not in OUTCOMES:
            raise ValueError(f"unknown outcome {outcome!r}")
        stamp = time.time() if wall is None else float(wall)
        entry = HistoryEntry("attempt", float(at), tuple(sorted(set(restart_set))), outcome, detail, stamp)
        self._append(entry)
        return entry

    def mark_recovered(self, at: float) -> HistoryEntry:
        """Close the episode: the system is healthy again; earlier attempts stop counting as tried."""
        entry = HistoryEntry("recovered", float(at), wall=time.time())
        self._append(entry)
        return entry

    def _append(self, entry: HistoryEntry) -> None:
        with self._lock:
            self._entries.append(entry)
            if self.path is not None:
                self._save_locked(self.path)

    def _save_locked(self, path: Path) -> None:
        data = {"format": FORMAT, "entries": [e.to_json() for e in self._entries]}
        atomic_write_text(path, json.dumps(data, indent=1) + "\n")
        now = time.time()
        for stale in path.parent.glob(f".{path.name}.*.tmp"):
            try:  # another writer's file may be in flight: only remove old ones
                if now - stale.stat().st_mtime > STALE_SECONDS:
                    stale.unlink()
            except OSError:
                pass

    def save(self) -> None:
        """Write the file now (every change already does)."""
        with self._lock:
            if self.path is not None:
                self._save_locked(self.path)
