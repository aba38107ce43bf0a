"""The persistent history of repairs tried, so a supervisor restart does not repeat one blindly.

The seed (end of Section 6.4) notes that ``repair`` may keep trying the same
correcting action without success, and that "storing informations about former
actions ... avoids to take the same actions twice".  This module stores them.

The file is JSON lines, one entry a line, appended and never rewritten in place::

    {"kind": "begin", "attempt": "3f2a...", "restart_set": ["BE", "MO"], "stop_order": ["BE", "MO"],
     "start_order": ["MO", "BE"], "at": 12.5, "wall": 1765584000.1}
    {"kind": "attempt", "attempt": "3f2a...", "restart_set": ["BE", "MO"], "at": 12.5,
     "wall": 1765584000.1, "outcome": "repaired", "detail": "", "stopped": ["BE", "MO"],
     "started": ["MO", "BE"], "failed": []}
    {"kind": "recovered", "at": 20.0, "wall": 1765584007.6}
    {"kind": "acknowledged", "at": 30.0, "wall": 1765584017.6, "stack": "7a883cc557e46b86",
     "by": "mbd history reset", "detail": "restart budget of the stack spent: ..."}

Every entry written for a known stack carries ``stack``: the
:meth:`~mbd.repair.stack.StackIdentity.key` of the stack's life it was for
(``namespace/id``, or the id alone).  A history read for a stack
(``RepairHistory(path, stack=KEY)``) sees only that stack's entries: its
episodes, tried sets, interrupted repair and the attempts that count against the
budgets; a new stack starts with a fresh history, a supervisor restarted on the
same stack finds its own.  Entries without ``stack`` (older files, or a stack
that does not say who it is) are seen by a history read without a stack only.
``acknowledged`` is the operator's acknowledgement (``mbd history reset``): it
closes the stack's episode as ``recovered`` does, and the attempts before it no
longer count against any budget nor keep the stack escalated; nothing is deleted.

``begin`` is written before the first component of a repair is stopped;
``attempt`` when the repair ended (``outcome``: ``repaired``, ``failed``,
``escalated``, ``timeout``, ``error``, or ``completed`` for an interrupted
repair finished by a later executor).  A ``begin`` with no ``attempt`` of the
same id is an *interrupted* repair (:meth:`RepairHistory.interrupted`): the
supervisor died in the middle of it.  ``recovered`` is written once the
monitoring confirms the system is healthy again: it closes the episode, and
attempts before it no longer count as tried, so the same fault next week is
repaired the same way again.  ``at`` is the caller's clock, ``wall`` the wall
clock.

Older files are read too: the JSON object ``{"format": 1, "entries": [...]}``
and the short form a person writes, a list of restart sets tried
(``[["BE", "MO"], ["WM"]]``, each an attempt that failed).  The first append
converts such a file to JSON lines.

Safety, in the manner of a write-ahead log:

- every append takes an exclusive ``fcntl.flock`` on the file, first reads
  what other writers appended since (so two executors sharing one file see
  each other's entries and neither loses one), then writes one line with
  ``O_APPEND`` and fsyncs it;
- a line torn by a SIGKILL mid-write is the file's last line and has no
  newline: readers skip it, and the next append starts a fresh line;
- bounded: once the file passes ``max_bytes`` (:data:`DEFAULT_MAX_BYTES`,
  1 MiB) it is compacted under the lock: the newest entries are kept, at most
  :data:`KEEP_ENTRIES` and half of ``max_bytes`` (and an unended ``begin``),
  written to a temporary file, fsynced and renamed over the old one.  Other
  writers notice the new file (its inode changed) and read it again;
- private: created mode 0600, never through a symbolic link (``O_NOFOLLOW``; a
  history path that is a link is refused);
- a write that fails (a full disk, ``ulimit -f``) is cut off again (no torn line)
  and the entry is kept in memory only: repairs go on without a durable history
  rather than never, and :attr:`RepairHistory.failure` and ``on_failure`` say so
  (the supervisor logs a ``history-failed`` event naming the risk: a successor
  started after a crash may not know of a repair begun meanwhile).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from mbd.errors import RepairError
from mbd.formats import strict_json
from mbd.formats.input_file import is_regular_file
from mbd.repair.outcome import RECORDED_OUTCOMES, Outcome

__all__ = [
    "DEFAULT_MAX_BYTES",
    "HistoryEntry",
    "KEEP_ENTRIES",
    "OUTCOMES",
    "RepairHistory",
    "atomic_write_text",
]

FORMAT = 1
#: How an attempt can end (the executor's outcomes but ``refused``, which is no attempt).
OUTCOMES = RECORDED_OUTCOMES
KINDS = frozenset({"begin", "attempt", "recovered", "acknowledged"})
#: The history file is compacted once it grows past this many bytes.
DEFAULT_MAX_BYTES = 1024 * 1024
#: How many entries a compaction keeps (the newest).
KEEP_ENTRIES = 1000
#: A line longer than this is not a history entry (a reader refuses it).
MAX_LINE = 64 * 1024
#: Temporary files older than this are left-overs of a crash and are removed.
STALE_SECONDS = 60.0


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: temp file, flush, fsync, rename, fsync the folder."""
    import tempfile  # on the first write, not in every process that reads histories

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
    _fsync_folder(folder)


def _fsync_folder(folder: Path) -> None:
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
    """One line of the history: the begin or the end of a repair attempt, or the end of an episode."""

    kind: str  # "begin", "attempt", "recovered" or "acknowledged"
    at: float
    restart_set: tuple[str, ...] = ()
    outcome: Outcome | str = ""  # an Outcome for an attempt, "" for the other kinds
    detail: str = ""
    wall: float | None = None
    attempt: str = ""
    stop_order: tuple[str, ...] = ()
    start_order: tuple[str, ...] = ()
    stopped: tuple[str, ...] = ()
    started: tuple[str, ...] = ()
    failed: tuple[str, ...] = ()
    stack: str = ""  # the stack's life it was for; "" unknown (an older file)
    by: str = ""  # who acknowledged (kind "acknowledged")

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"kind": self.kind, "at": self.at, "wall": self.wall}
        if self.stack:
            data["stack"] = self.stack
        if self.kind == "acknowledged":
            data.update(by=self.by, detail=self.detail)
        if self.kind == "begin":
            data.update(
                attempt=self.attempt,
                restart_set=list(self.restart_set),
                stop_order=list(self.stop_order),
                start_order=list(self.start_order),
            )
        elif self.kind == "attempt":
            data.update(
                attempt=self.attempt,
                restart_set=list(self.restart_set),
                outcome=self.outcome,
                detail=self.detail,
                stopped=list(self.stopped),
                started=list(self.started),
                failed=list(self.failed),
            )
        return data


def _names(raw: dict[str, Any], key: str, where: str, source: str) -> tuple[str, ...]:
    value = raw.get(key, [])
    if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
        raise RepairError(f"history {where}: {key!r} must be a list of component names", source)
    return tuple(value)


def _number(raw: dict[str, Any], key: str, where: str, source: str, default: float | None) -> float | None:
    value = raw.get(key, default)
    if value is None:
        return None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise RepairError(f"history {where}: {key!r} must be a number, not {str(value)[:40]!r}", source)
    return float(value)


def _entry_from_json(raw: Any, source: str, where: str) -> HistoryEntry:
    if not isinstance(raw, dict):
        raise RepairError(f"history {where} is not an object", source)
    kind = raw.get("kind", "attempt")
    if not isinstance(kind, str) or kind not in KINDS:
        raise RepairError(
            f"history {where}: unknown kind {str(kind)[:40]!r} (begin, attempt, recovered or acknowledged)", source
        )
    at = _number(raw, "at", where, source, 0.0)
    if at is None:  # "at": null
        raise RepairError(f"history {where}: 'at' must be a number, not null", source)
    wall = _number(raw, "wall", where, source, None)
    stack = raw.get("stack", "")
    if not isinstance(stack, str) or len(stack) > 200:
        raise RepairError(f"history {where}: 'stack' must be a stack id (text)", source)
    if kind == "recovered":
        return HistoryEntry("recovered", at, wall=wall, stack=stack)
    if kind == "acknowledged":
        by, detail = raw.get("by", ""), raw.get("detail", "")
        if not isinstance(by, str) or not isinstance(detail, str):
            raise RepairError(f"history {where}: 'by' and 'detail' must be text", source)
        return HistoryEntry("acknowledged", at, detail=detail, wall=wall, stack=stack, by=by)
    if "restart_set" not in raw:
        raise RepairError(f"history {where}: 'restart_set' must be a list of component names", source)
    names = tuple(sorted(set(_names(raw, "restart_set", where, source))))
    attempt = raw.get("attempt", "")
    if not isinstance(attempt, str):
        raise RepairError(f"history {where}: 'attempt' must be a string", source)
    if kind == "begin":
        return HistoryEntry(
            "begin",
            at,
            names,
            wall=wall,
            attempt=attempt,
            stop_order=_names(raw, "stop_order", where, source),
            start_order=_names(raw, "start_order", where, source),
            stack=stack,
        )
    outcome = raw.get("outcome", "failed")
    if not isinstance(outcome, str) or outcome not in OUTCOMES:
        raise RepairError(
            f"history {where}: unknown outcome {str(outcome)[:40]!r} (one of {', '.join(sorted(OUTCOMES))})", source
        )
    return HistoryEntry(
        "attempt",
        at,
        names,
        Outcome(outcome),
        str(raw.get("detail", "")),
        wall,
        attempt,
        stopped=_names(raw, "stopped", where, source),
        started=_names(raw, "started", where, source),
        failed=_names(raw, "failed", where, source),
        stack=stack,
    )


def _parse_legacy(text: str, source: str) -> list[HistoryEntry] | None:
    """The whole-file forms (format 1 object, short list); None when ``text`` is JSON lines."""
    stripped = text.lstrip()
    if not stripped.startswith("["):
        if not stripped.startswith("{"):
            return None
        try:
            data = strict_json.parse(text)
        except strict_json.JsonInputError:
            return None  # JSON lines (or a broken legacy file: reported line by line)
        if not isinstance(data, dict) or "kind" in data:
            return None
    else:
        data = strict_json.loads(text, source, RepairError)
        data = {"entries": [{"restart_set": item} if isinstance(item, list) else item for item in data]}
    if not isinstance(data.get("entries"), list):
        raise RepairError(
            "history must be JSON lines, an object with a list 'entries', or a list of restart sets", source
        )
    if data.get("format", FORMAT) != FORMAT:
        raise RepairError(
            f"history format {repr(data.get('format'))[:20]} is not supported (expected {FORMAT})", source
        )
    return [_entry_from_json(raw, source, f"entry {i + 1}") for i, raw in enumerate(data["entries"])]


_LINE_START = b'{"kind":'


def _parse_lines(data: bytes, source: str, first_line: int = 1) -> tuple[list[HistoryEntry], int]:
    """Entries of complete lines in ``data``; returns them and the bytes consumed (a torn last line is left)."""
    entries: list[HistoryEntry] = []
    consumed = 0
    lineno = first_line
    while consumed < len(data):
        end = data.find(b"\n", consumed)
        if end < 0:
            tail = data[consumed:].strip()
            if not tail or tail.startswith(_LINE_START) or _LINE_START.startswith(tail):
                break  # a line torn by a crash mid-write (every line starts so): not (yet) an entry
            end = len(data)  # not a torn entry: a line that must parse
        raw = data[consumed:end]
        consumed = min(len(data), end + 1)
        if raw.strip():
            if len(raw) > MAX_LINE:
                raise RepairError(f"history line is longer than {MAX_LINE} bytes", source, lineno)
            try:
                parsed = strict_json.parse(raw.decode("utf-8"))
            except strict_json.JsonInputError as error:
                if raw.startswith(_LINE_START) and error.message.startswith("not valid JSON"):
                    lineno += 1  # torn by a crash; the next writer started a new line
                    continue
                raise RepairError(f"history is not JSON: {error.message}", source, lineno) from None
            except UnicodeDecodeError:
                raise RepairError("history is not UTF-8", source, lineno) from None
            except RecursionError:
                raise RepairError("history line is nested too deeply", source, lineno) from None
            except json.JSONDecodeError as error:
                if raw.startswith(_LINE_START):  # torn by a crash; the next writer started a new line
                    lineno += 1
                    continue
                raise RepairError(f"history is not JSON: {error.msg}", source, lineno, error.colno) from None
            entries.append(_entry_from_json(parsed, source, f"line {lineno}"))
        lineno += 1
    return entries, consumed


class RepairHistory:
    """The repairs tried, kept in memory and (with a ``path``) in a JSON-lines file.

    ``RepairHistory(path)`` reads the file if it exists (a missing file is an
    empty history).  A file that is not a history raises :class:`RepairError`
    naming it (and the line).  Thread-safe, and safe for several processes
    sharing one file (see the module docstring).  ``stack`` is the stack in force
    (:attr:`stack`).  ``fsync=False`` skips the
    fsync of each append (for tests and benchmarks; a crash of the machine,
    not of the process, may then lose the newest entries).
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        max_bytes: int = DEFAULT_MAX_BYTES,
        keep: int = KEEP_ENTRIES,
        fsync: bool = True,
        stack: str | None = None,
    ) -> None:
        if keep < 1 or max_bytes < 1:
            raise ValueError("keep and max_bytes must be positive")
        self.path = Path(path) if path is not None else None
        #: The stack in force (its identity's key): what is read is its entries, what is written is
        #: stamped with it.  None: every entry, written without a stack.
        self.stack = stack
        self.max_bytes = max_bytes
        self.keep = keep
        self.fsync = fsync
        self._lock = threading.Lock()
        self._entries: list[HistoryEntry] = []
        self._offset = 0  # bytes of the file read so far
        self._lines = 0
        self._inode: tuple[int, int] | None = None
        self._legacy = False
        #: Why the newest entries are in memory only (empty while the file takes them).
        self.failure = ""
        #: Called with :attr:`failure` when writing starts failing, and with "" when it works again.
        self.on_failure: Callable[[str], None] | None = None
        if self.path is not None:
            if os.path.islink(self.path):
                raise RepairError(
                    "history is a symbolic link: refused (the file is written, never a link's target)", str(self.path)
                )
            if os.path.lexists(self.path) and not is_regular_file(self.path):
                try:
                    os.stat(self.path)
                except OSError as error:
                    raise RepairError(f"cannot read history: {error.strerror}", str(self.path)) from None
                raise RepairError("history is not a regular file", str(self.path))
            with self._lock:
                self._refresh_locked()
                if self.path.parent.is_dir():
                    self._remove_stale_locked()  # temporary files of a compaction a crash interrupted

    # -- reading the file --------------------------------------------------------

    def _refresh_locked(self) -> None:
        """Read what was appended to the file since we last looked (all of it if it was replaced)."""
        assert self.path is not None
        source = str(self.path)
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except FileNotFoundError:
            self._entries, self._offset, self._lines, self._inode = [], 0, 0, None
            return
        except OSError as error:
            raise RepairError(f"cannot read history: {error.strerror}", source) from None
        try:
            info = os.fstat(fd)
            inode = (info.st_dev, info.st_ino)
            if inode != self._inode or info.st_size < self._offset:
                self._entries, self._offset, self._lines, self._legacy = [], 0, 0, False
                self._inode = inode
            if info.st_size == self._offset:
                return
            os.lseek(fd, self._offset, os.SEEK_SET)
            chunks = []
            while True:
                chunk = os.read(fd, 1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
            data = b"".join(chunks)
        finally:
            os.close(fd)
        if self._offset == 0:
            try:
                text = data.decode("utf-8")
            except UnicodeDecodeError:
                text = ""
            legacy = _parse_legacy(text, source) if text else None
            if legacy is not None:
                self._entries, self._offset, self._legacy = legacy, len(data), True
                return
        entries, consumed = _parse_lines(data, source, self._lines + 1)
        self._entries.extend(entries)
        self._offset += consumed
        self._lines += data[:consumed].count(b"\n")

    def reload(self) -> None:
        """Read what other writers appended to the file since."""
        if self.path is not None:
            with self._lock:
                self._refresh_locked()

    # -- reading -------------------------------------------------------------

    @property
    def entries(self) -> tuple[HistoryEntry, ...]:
        """Every entry, oldest first."""
        with self._lock:
            return tuple(self._entries)

    def use_stack(self, stack: str | None) -> None:
        """Read and write for the stack ``stack`` from now on (None: every entry)."""
        with self._lock:
            self.stack = stack

    def _mine_locked(self) -> list[HistoryEntry]:
        stack = self.stack
        return self._entries if stack is None else [e for e in self._entries if e.stack == stack]

    def own_entries(self) -> tuple[HistoryEntry, ...]:
        """The entries of the stack in force (every entry without one), oldest first."""
        with self._lock:
            return tuple(self._mine_locked())

    def since_acknowledged(self) -> tuple[HistoryEntry, ...]:
        """The stack's entries after its newest acknowledgement (all of them without one)."""
        with self._lock:
            mine = self._mine_locked()
        for index in range(len(mine) - 1, -1, -1):
            if mine[index].kind == "acknowledged":
                return tuple(mine[index + 1 :])
        return tuple(mine)

    def acknowledgements(self) -> tuple[HistoryEntry, ...]:
        """The stack's acknowledgements, oldest first."""
        with self._lock:
            return tuple(e for e in self._mine_locked() if e.kind == "acknowledged")

    def stack_in_force(self) -> str | None:
        """The stack of the newest entry that names one (for a reader that does not know it)."""
        with self._lock:
            for entry in reversed(self._entries):
                if entry.stack:
                    return entry.stack
        return None

    def _episode_locked(self) -> list[HistoryEntry]:
        current: list[HistoryEntry] = []
        for entry in self._mine_locked():
            if entry.kind in ("recovered", "acknowledged"):
                current = []
            else:
                current.append(entry)
        return current

    def attempts(self) -> tuple[HistoryEntry, ...]:
        """The repair attempts of the current episode (since the last ``recovered``), oldest first:
        every ended attempt, and every begun one that never ended (as outcome ``""``)."""
        with self._lock:
            episode = self._episode_locked()
        ended = {e.attempt for e in episode if e.kind == "attempt" and e.attempt}
        return tuple(e for e in episode if e.kind == "attempt" or (e.kind == "begin" and e.attempt not in ended))

    def interrupted(self) -> HistoryEntry | None:
        """The newest ``begin`` whose attempt never ended (the supervisor died during it), if any."""
        with self._lock:
            mine = self._mine_locked()
            ended = {e.attempt for e in mine if e.kind == "attempt" and e.attempt}
            for entry in reversed(mine):
                if entry.kind == "begin":
                    return None if entry.attempt in ended else entry
        return None

    def tried_sets(self) -> frozenset[frozenset[str]]:
        """The restart sets tried in the current episode (begun or ended)."""
        return frozenset(frozenset(e.restart_set) for e in self.attempts())

    def was_tried(self, restart_set: Iterable[str]) -> bool:
        """Whether this restart set was tried in the current episode."""
        return frozenset(restart_set) in self.tried_sets()

    # -- writing -------------------------------------------------------------

    def begin(
        self,
        attempt: str,
        restart_set: Iterable[str],
        stop_order: Iterable[str],
        start_order: Iterable[str],
        at: float,
        wall: float | None = None,
    ) -> HistoryEntry:
        """Record that a repair begins (before its first stop)."""
        entry = HistoryEntry(
            "begin",
            float(at),
            tuple(sorted(set(restart_set))),
            wall=time.time() if wall is None else float(wall),
            attempt=attempt,
            stop_order=tuple(stop_order),
            start_order=tuple(start_order),
            stack=self.stack or "",
        )
        self._append(entry)
        return entry

    def record(
        self,
        restart_set: Iterable[str],
        at: float,
        outcome: str,
        detail: str = "",
        wall: float | None = None,
        *,
        attempt: str = "",
        stopped: Iterable[str] = (),
        started: Iterable[str] = (),
        failed: Iterable[str] = (),
    ) -> HistoryEntry:
        """Record how a repair attempt ended.  ``wall`` is the wall time of ``at`` (default: now)."""
        if outcome not in OUTCOMES:
            raise ValueError(f"unknown outcome {outcome!r}")
        stamp = time.time() if wall is None else float(wall)
        entry = HistoryEntry(
            "attempt",
            float(at),
            tuple(sorted(set(restart_set))),
            Outcome(outcome),
            detail,
            stamp,
            attempt,
            stopped=tuple(stopped),
            started=tuple(started),
            failed=tuple(failed),
            stack=self.stack or "",
        )
        self._append(entry)
        return entry

    def mark_recovered(self, at: float) -> HistoryEntry:
        """Close the episode: the system is healthy again; earlier attempts stop counting as tried."""
        entry = HistoryEntry("recovered", float(at), wall=time.time(), stack=self.stack or "")
        self._append(entry)
        return entry

    def acknowledge(self, at: float, by: str = "", detail: str = "", wall: float | None = None) -> HistoryEntry:
        """Record the operator's acknowledgement for the stack in force: its escalation ends, its
        budgets start afresh, its episode closes (nothing is deleted)."""
        entry = HistoryEntry(
            "acknowledged",
            float(at),
            detail=detail[:1000],
            wall=time.time() if wall is None else wall,
            stack=self.stack or "",
            by=by[:200],
        )
        self._append(entry)
        return entry

    def _append(self, entry: HistoryEntry) -> None:
        line = (json.dumps(entry.to_json(), separators=(",", ":"), allow_nan=False) + "\n").encode("utf-8")
        with self._lock:
            if self.path is None:
                self._entries.append(entry)
                return
            try:
                fd = self._open_locked_file()
            except OSError as error:
                self._unwritten(entry, error)
                return
            try:
                info = os.fstat(fd)
                if (info.st_dev, info.st_ino) != self._inode or info.st_size != self._offset:
                    self._refresh_locked()  # another writer appended or compacted since
                if self._legacy:
                    self._convert_locked()
                    os.close(fd)
                    fd = self._open_locked_file()
                    self._refresh_locked()
                size = os.fstat(fd).st_size
                if size > self._offset:  # a torn line at the end (a crash mid-write): start afresh
                    line = b"\n" + line
                    self._lines += 1
                try:
                    written = os.write(fd, line)
                    if written != len(line):
                        raise OSError(errno.ENOSPC, f"only {written} of {len(line)} bytes written")
                    if self.fsync:
                        os.fsync(fd)
                except OSError as error:
                    try:
                        os.ftruncate(fd, size)  # no torn line left behind
                    except OSError:
                        pass
                    self._unwritten(entry, error)
                    return
                if self.failure:
                    self.failure = ""
                    if self.on_failure is not None:
                        self.on_failure("")
                self._entries.append(entry)
                self._offset = size + len(line)
                self._lines += 1
                if self._offset > self.max_bytes:
                    try:
                        self._compact_locked()
                    except OSError:  # no room to compact: the line is written; compacted at a later append
                        pass
            finally:
                os.close(fd)  # closing releases the lock

    def _unwritten(self, entry: HistoryEntry, error: OSError) -> None:
        """An entry the file could not take: kept in memory only, and said once (:attr:`failure`)."""
        self._entries.append(entry)
        if not self.failure:
            self.failure = f"{self.path}: {error.strerror or error}"
            if self.on_failure is not None:
                self.on_failure(self.failure)

    def _open_locked_file(self) -> int:
        """Open the file for appending and lock it; the file that is at ``path`` once locked."""
        assert self.path is not None
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
            fcntl.flock(fd, fcntl.LOCK_EX)
            info = os.fstat(fd)
            if (info.st_dev, info.st_ino) == self._inode_of_path():
                return fd
            os.close(fd)  # replaced by another writer's compaction between our open and our lock

    def _inode_of_path(self) -> tuple[int, int] | None:
        assert self.path is not None
        try:
            info = os.stat(self.path)
        except FileNotFoundError:
            return None
        return (info.st_dev, info.st_ino)

    def _write_all_locked(self, entries: list[HistoryEntry]) -> None:
        assert self.path is not None
        text = "".join(json.dumps(e.to_json(), separators=(",", ":"), allow_nan=False) + "\n" for e in entries)
        atomic_write_text(self.path, text)
        info = os.stat(self.path)
        self._entries, self._offset, self._inode = list(entries), info.st_size, (info.st_dev, info.st_ino)
        self._lines, self._legacy = len(entries), False

    def _convert_locked(self) -> None:
        self._write_all_locked(self._entries)

    def _compact_locked(self) -> None:
        """Keep the newest entries, at most ``keep`` and half of ``max_bytes``, and the unended begin
        if it is older (held under the file lock)."""
        ended = {e.attempt for e in self._entries if e.kind == "attempt"}
        kept: list[HistoryEntry] = []
        size = 0
        for entry in reversed(self._entries):
            size += len(json.dumps(entry.to_json(), separators=(",", ":"))) + 1
            if len(kept) >= self.keep or (kept and size > self.max_bytes // 2):
                break
            kept.append(entry)
        kept.reverse()
        if not any(e.kind == "begin" and e.attempt not in ended for e in kept):
            for entry in reversed(self._entries[: len(self._entries) - len(kept)]):
                if entry.kind == "begin" and entry.attempt not in ended:
                    kept.insert(0, entry)
                    break
        self._write_all_locked(kept)
        self._remove_stale_locked()

    def _remove_stale_locked(self) -> None:
        assert self.path is not None
        now = time.time()
        for stale in self.path.parent.glob(f".{self.path.name}.*.tmp"):
            try:  # another writer's file may be in flight: only remove old ones
                if now - stale.stat().st_mtime > STALE_SECONDS:
                    stale.unlink()
            except OSError:
                pass

    def save(self) -> None:
        """Nothing to do: every change is appended to the file when it is made."""
