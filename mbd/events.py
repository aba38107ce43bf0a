"""The supervisor's events: one frozen dataclass per kind, and a bounded log of them.

Everything the supervisor sees, concludes and does is one :class:`Event` in one
:class:`EventLog` (the seed's Section 6.3 monitoring loop, Section 6.4 repair and
Section 7.4 findings, as the seed's Figures 6.5 and 6.6 draw them).  The report of
``mbd demo``, the live view and the timing diagram are read from the log and from
nothing else, so a run has exactly one record.

On disk the log is JSON lines, one event per line, each an object with ``kind`` (an
:class:`EventKind` value), ``at`` (Unix seconds) and the fields of its class.
:func:`event_from_json` reads a line back into the same dataclass, and
:func:`read_events` reads a whole file (a line that is not an event is a
:class:`~mbd.errors.ObservationError` naming the file and line).

Bounds: the in-memory log keeps the newest ``capacity`` events (10,000 by
default); the file is rotated once it passes ``max_bytes`` (64 MiB by default),
keeping one previous file (``<name>.1``).

The file is created mode 0600 and never through a symbolic link (``O_NOFOLLOW``).
Writing it is best effort: a write that fails (a full disk, ``ulimit -f``) leaves
the file as it was before that line (no torn line), and the log goes on in memory and
to its listeners; the failure is said once (:attr:`EventLog.dropping`, a line on
standard error) and the file is tried again every :data:`RETRY_SECONDS` seconds.
"""

from __future__ import annotations

import enum
import json
import os
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, ClassVar, Iterable, Iterator, Mapping, Sequence

from mbd.errors import ObservationError, UsageError

__all__ = [
    "EventKind",
    "Event",
    "Started",
    "Stopped",
    "Observation",
    "Detection",
    "Diagnosis",
    "NoDiagnosis",
    "Plan",
    "RepairStarted",
    "Repair",
    "Action",
    "Finding",
    "Escalation",
    "RepairRefused",
    "Acknowledged",
    "Recovered",
    "TestStarted",
    "TestDone",
    "StackUnavailable",
    "StackBack",
    "HistoryFailed",
    "EVENT_TYPES",
    "event_to_json",
    "event_from_json",
    "read_events",
    "EventLog",
]


class EventKind(str, enum.Enum):
    """What an event is; the value is the ``kind`` field on disk."""

    STARTED = "started"
    STOPPED = "stopped"
    OBSERVATION = "observation"
    DETECTION = "detection"
    DIAGNOSIS = "diagnosis"
    NO_DIAGNOSIS = "no-diagnosis"
    PLAN = "plan"
    REPAIR_STARTED = "repair-started"
    REPAIR = "repair"
    ACTION = "action"
    FINDING = "finding"
    ESCALATION = "escalation"
    REPAIR_REFUSED = "repair-refused"
    ACKNOWLEDGED = "acknowledged"
    RECOVERED = "recovered"
    TEST_STARTED = "test-started"
    TEST = "test"
    STACK_UNAVAILABLE = "stack-unavailable"
    STACK_BACK = "stack-back"
    HISTORY_FAILED = "history-failed"


@dataclass(frozen=True)
class Event:
    """The common part of every event: when it happened, in Unix seconds."""

    KIND: ClassVar[EventKind]
    at: float

    @property
    def kind(self) -> EventKind:
        return self.KIND

    def components(self) -> frozenset[str]:
        """The components this event names (for filtering a view by component)."""
        return frozenset()


@dataclass(frozen=True)
class Started(Event):
    """The supervisor started: which model, which process, which stable window, which
    stack (its id, empty when the launcher does not say; ``namespace/id`` with a namespace),
    which atoms are software observations."""

    KIND: ClassVar[EventKind] = EventKind.STARTED
    model: str = ""
    pid: int = 0
    stable: str = "auto"
    dry_run: bool = False
    stack: str = ""
    escalated: str = ""  # the escalation it inherits from the history (the reason), "" none
    #: The model's software observations (its theory's, :func:`mbd.health.software_observations`),
    #: so a drawing of the log tells them without the model; empty in logs written before.
    software: tuple[str, ...] = ()


@dataclass(frozen=True)
class Stopped(Event):
    """The supervisor stopped; ``repair`` says what became of a running repair
    (``none``, ``finished`` or ``abandoned``)."""

    KIND: ClassVar[EventKind] = EventKind.STOPPED
    reason: str = ""
    repair: str = "none"


@dataclass(frozen=True)
class Observation(Event):
    """One observation atom changed value (``None``: unknown)."""

    KIND: ClassVar[EventKind] = EventKind.OBSERVATION
    atom: str = ""
    value: bool | None = None


@dataclass(frozen=True)
class Detection(Event):
    """The observations contradict the model (or changed while they do): the false
    observations and those that changed since the last consistent picture."""

    KIND: ClassVar[EventKind] = EventKind.DETECTION
    observations: Mapping[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class Diagnosis(Event):
    """The minimal diagnoses of a stable inconsistent picture, with the conflicts
    behind them, the observations they rest on, and the engine's time.  When the model's
    repair policy chooses by probability, the diagnoses come most probable first with
    their posteriors in ``probabilities`` (docs/ambiguity.md); else it is empty."""

    KIND: ClassVar[EventKind] = EventKind.DIAGNOSIS
    diagnoses: Sequence[Sequence[str]] = ()
    conflicts: Sequence[Sequence[str]] = ()
    observations: Mapping[str, bool] = field(default_factory=dict)
    seconds: float = 0.0
    probabilities: Sequence[float] = ()

    def components(self) -> frozenset[str]:
        return frozenset(c for d in self.diagnoses for c in d)


@dataclass(frozen=True)
class NoDiagnosis(Event):
    """No diagnosis: ``reason`` is ``limit`` (a search limit was hit) or
    ``contradiction`` (the observations contradict the model whatever is faulty)."""

    KIND: ClassVar[EventKind] = EventKind.NO_DIAGNOSIS
    reason: str = ""
    observations: Mapping[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class Plan(Event):
    """The repair chosen for a diagnosis (seed Section 6.4, Corollary 5)."""

    KIND: ClassVar[EventKind] = EventKind.PLAN
    diagnoses: Sequence[Sequence[str]] = ()
    chosen: Sequence[str] = ()
    stop_order: Sequence[str] = ()
    start_order: Sequence[str] = ()
    actions: Sequence[Mapping[str, str]] = ()
    dry_run: bool = False

    def components(self) -> frozenset[str]:
        return frozenset(self.chosen) | frozenset(a.get("component", "") for a in self.actions) - {""}


@dataclass(frozen=True)
class RepairStarted(Event):
    """A repair began: these components are about to be stopped and started."""

    KIND: ClassVar[EventKind] = EventKind.REPAIR_STARTED
    attempt: str = ""
    stop_order: Sequence[str] = ()
    start_order: Sequence[str] = ()

    def components(self) -> frozenset[str]:
        return frozenset(self.stop_order) | frozenset(self.start_order)


@dataclass(frozen=True)
class Repair(Event):
    """A repair ended.  ``outcome``: ``repaired``, ``failed``, ``timeout``, ``error``,
    ``escalated``, ``completed`` (an interrupted repair finished after a restart)."""

    KIND: ClassVar[EventKind] = EventKind.REPAIR
    attempt: str = ""
    outcome: str = ""
    stopped: Sequence[str] = ()
    started: Sequence[str] = ()
    failed: Sequence[str] = ()
    started_at: float = 0.0
    done_at: float = 0.0
    detail: str = ""

    def components(self) -> frozenset[str]:
        return frozenset(self.stopped) | frozenset(self.started) | frozenset(self.failed)


@dataclass(frozen=True)
class Action(Event):
    """A hardware repair action (seed Section 7.2): ``action`` on ``component``."""

    KIND: ClassVar[EventKind] = EventKind.ACTION
    component: str = ""
    action: str = ""
    outcome: str = ""
    detail: str = ""

    def components(self) -> frozenset[str]:
        return frozenset({self.component})


@dataclass(frozen=True)
class Finding(Event):
    """A diagnosis with nothing to restart (seed Section 7.4: the robot is blocked),
    published for the planner with the observations behind it."""

    KIND: ClassVar[EventKind] = EventKind.FINDING
    diagnoses: Sequence[Sequence[str]] = ()
    observations: Mapping[str, bool] = field(default_factory=dict)
    detail: str = ""

    def components(self) -> frozenset[str]:
        return frozenset(c for d in self.diagnoses for c in d)


@dataclass(frozen=True)
class Escalation(Event):
    """A restart budget is spent: the model's safe action was taken (once)."""

    KIND: ClassVar[EventKind] = EventKind.ESCALATION
    component: str = ""
    safe_action: str = ""
    components_acted: Sequence[str] = ()
    detail: str = ""

    def components(self) -> frozenset[str]:
        return frozenset({self.component}) | frozenset(self.components_acted) - {""}


@dataclass(frozen=True)
class RepairRefused(Event):
    """A diagnosis would have restarted ``chosen`` but a spent budget refuses it:
    ``budget`` which (``the stack`` or ``component X``), spent ``since`` (Unix seconds),
    ``acknowledge`` how to end it; ``reason`` says all of it in one line."""

    KIND: ClassVar[EventKind] = EventKind.REPAIR_REFUSED
    chosen: Sequence[str] = ()
    reason: str = ""
    budget: str = ""
    since: float = 0.0
    acknowledge: str = ""

    def components(self) -> frozenset[str]:
        return frozenset(self.chosen)


@dataclass(frozen=True)
class Acknowledged(Event):
    """The operator acknowledged the escalation (``by``: how): budgets start afresh, the next
    fault is repaired; ``detail`` is the escalation it ended."""

    KIND: ClassVar[EventKind] = EventKind.ACKNOWLEDGED
    by: str = ""
    detail: str = ""


@dataclass(frozen=True)
class Recovered(Event):
    """The observations agree with the model again after a repair or a finding."""

    KIND: ClassVar[EventKind] = EventKind.RECOVERED


@dataclass(frozen=True)
class TestStarted(Event):
    """An active test starts (:mod:`mbd.supervision.active_tests`): it would split the
    ambiguous ``diagnoses`` (posteriors ``probabilities``) from ``entropy`` bits to an
    expected ``expected_entropy``."""

    __test__ = False  # not a pytest test class
    KIND: ClassVar[EventKind] = EventKind.TEST_STARTED
    test: str = ""
    reveals: Sequence[str] = ()
    diagnoses: Sequence[Sequence[str]] = ()
    probabilities: Sequence[float] = ()
    entropy: float = 0.0
    expected_entropy: float = 0.0

    def components(self) -> frozenset[str]:
        return frozenset(c for d in self.diagnoses for c in d)


@dataclass(frozen=True)
class TestDone(Event):
    """An active test ended: ``outcome`` ``ok`` (``revealed`` holds what it read), ``failed``
    or ``timeout``; ``seconds`` it took; ``diagnoses`` after it (empty unless ``ok``)."""

    __test__ = False
    KIND: ClassVar[EventKind] = EventKind.TEST
    test: str = ""
    outcome: str = ""
    revealed: Mapping[str, bool] = field(default_factory=dict)
    seconds: float = 0.0
    diagnoses: Sequence[Sequence[str]] = ()
    detail: str = ""

    def components(self) -> frozenset[str]:
        return frozenset(c for d in self.diagnoses for c in d)


@dataclass(frozen=True)
class StackUnavailable(Event):
    """The stack stopped answering (``detail``: what did not answer); until :class:`StackBack`
    the supervisor diagnoses nothing and its health is unknown."""

    KIND: ClassVar[EventKind] = EventKind.STACK_UNAVAILABLE
    detail: str = ""


@dataclass(frozen=True)
class StackBack(Event):
    """The stack answers again after ``seconds`` without answering; supervision resumes."""

    KIND: ClassVar[EventKind] = EventKind.STACK_BACK
    seconds: float = 0.0


@dataclass(frozen=True)
class HistoryFailed(Event):
    """The repair history cannot be written (``detail``): repairs go on with it in memory only,
    at the risk ``risk`` says; ``detail`` empty: it is written again."""

    KIND: ClassVar[EventKind] = EventKind.HISTORY_FAILED
    detail: str = ""
    risk: str = ""


EVENT_TYPES: dict[EventKind, type[Event]] = {
    cls.KIND: cls
    for cls in (
        Started,
        Stopped,
        Observation,
        Detection,
        Diagnosis,
        NoDiagnosis,
        Plan,
        RepairStarted,
        Repair,
        Action,
        Finding,
        Escalation,
        RepairRefused,
        Acknowledged,
        Recovered,
        TestStarted,
        TestDone,
        StackUnavailable,
        StackBack,
        HistoryFailed,
    )
}


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, frozenset, set)):
        items = [_plain(v) for v in value]
        return sorted(items) if isinstance(value, (frozenset, set)) else items
    return value


def event_to_json(event: Event) -> str:
    """One line of JSON: ``{"kind": ..., "at": ..., <fields>}``."""
    data: dict[str, Any] = {"kind": event.KIND.value}
    data.update({f.name: _plain(getattr(event, f.name)) for f in fields(event)})
    return json.dumps(data, separators=(", ", ": "), allow_nan=False)


def _freeze(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    if isinstance(value, dict):
        return {k: _freeze(v) for k, v in value.items()}
    return value


def event_from_json(line: str, source: str | None = None, lineno: int | None = None) -> Event:
    """The event one JSON line describes; unknown fields are ignored (newer writers)."""
    try:
        data = json.loads(line)
    except (ValueError, RecursionError) as exc:
        raise ObservationError(f"not a JSON event: {str(exc)[:200]}", source, lineno) from None
    if not isinstance(data, dict):
        raise ObservationError("an event must be a JSON object", source, lineno)
    try:
        cls = EVENT_TYPES[EventKind(data.get("kind"))]
    except ValueError:
        raise ObservationError(f"unknown event kind {str(data.get('kind'))[:80]!r}", source, lineno) from None
    at = data.get("at")
    if isinstance(at, bool) or not isinstance(at, (int, float)):
        raise ObservationError("an event needs a number 'at' (Unix seconds)", source, lineno)
    known = {f.name for f in fields(cls)}
    kwargs = {k: _freeze(v) for k, v in data.items() if k in known}
    kwargs["at"] = float(at)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ObservationError(f"bad {cls.KIND.value} event: {exc}", source, lineno) from None


def read_events(path: str | os.PathLike[str]) -> list[Event]:
    """Every event of a JSON-lines file, in order (blank lines skipped)."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as handle:
            return [event_from_json(line, name, n) for n, line in enumerate(handle, 1) if line.strip()]
    except OSError as exc:
        raise ObservationError(f"cannot read events: {exc.strerror or exc}", name) from None
    except UnicodeDecodeError:
        raise ObservationError("the event file is not UTF-8", name) from None


Listener = Callable[[Event], None]
#: Seconds between two tries of an event file whose writes fail.
RETRY_SECONDS = 5.0


def open_private_append(path: Path) -> int:
    """``path`` opened for appending, created 0600, never through a symbolic link; UsageError when it is one."""
    try:
        return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    except OSError:
        if os.path.islink(path):
            raise UsageError(
                "is a symbolic link: refused (the file is written, never its link's target)", str(path)
            ) from None
        raise


class EventLog:
    """The bounded, append-only log of one supervisor's events.

    ``append`` keeps the newest ``capacity`` events in memory, writes each as one
    JSON line to ``path`` (flushed at once, so a SIGKILL loses at most the line being
    written) and hands it to every listener; a listener that raises is dropped from
    that event's delivery, never fatal.  Thread-safe.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        capacity: int = 10_000,
        max_bytes: int = 64 * 1024 * 1024,
    ) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self.path = Path(path) if path is not None else None
        self.capacity = capacity
        self.max_bytes = max_bytes
        self._events: deque[Event] = deque(maxlen=capacity)
        self._listeners: list[Listener] = []
        self._lock = threading.Lock()
        self._fd: int | None = None
        self._size = 0
        #: Why events are not being written to the file (empty while they are).
        self.dropping = ""
        self.dropped = 0
        self._retry_at = 0.0
        if self.path is not None:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._open()
            except OSError as error:
                self._failed(error)

    def __enter__(self) -> EventLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        with self._lock:
            if self._fd is not None:
                os.close(self._fd)
                self._fd = None

    def _open(self) -> None:
        assert self.path is not None
        fd = open_private_append(self.path)
        self._fd, self._size = fd, os.fstat(fd).st_size

    def _failed(self, error: Exception) -> None:
        """Say once that events are dropped from the file; keep going without it."""
        self._retry_at = time.monotonic() + RETRY_SECONDS
        self.dropped += 1
        if not self.dropping:
            reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
            self.dropping = f"{self.path}: {reason}"
            print(
                f"mbd: events are not written to {self.dropping} (kept in memory and published; "
                f"tried again every {RETRY_SECONDS:g} s)",
                file=sys.stderr,
                flush=True,
            )

    def _write(self, data: bytes) -> None:
        """Append ``data`` whole or not at all (a failed write is cut off again)."""
        if self._fd is None:
            if time.monotonic() < self._retry_at:
                self.dropped += 1
                return
            try:
                self._open()
            except (OSError, UsageError) as error:
                self._failed(error)
                return
        assert self._fd is not None
        try:
            written = os.write(self._fd, data)
            if written != len(data):
                raise OSError(28, f"only {written} of {len(data)} bytes written")
        except OSError as error:
            try:
                os.ftruncate(self._fd, self._size)  # no torn line left behind
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None
            self._failed(error)
            return
        self._size += len(data)
        if self.dropping:
            print(f"mbd: events are written to {self.path} again ({self.dropped} dropped)", file=sys.stderr, flush=True)
            self.dropping, self.dropped = "", 0
        if self._size > self.max_bytes:
            try:
                self._rotate()
            except OSError as error:
                self._failed(error)

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener`` with every later event; returns the unsubscribe call."""
        with self._lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    def append(self, event: Event) -> Event:
        line = event_to_json(event)
        with self._lock:
            self._events.append(event)
            if self.path is not None:
                self._write((line + "\n").encode("utf-8"))
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(event)
            except Exception:  # a broken view never stops the supervisor
                pass
        return event

    def _rotate(self) -> None:
        assert self.path is not None and self._fd is not None
        os.close(self._fd)
        self._fd = None
        os.replace(self.path, self.path.with_name(self.path.name + ".1"))
        self._open()

    def extend(self, events: Iterable[Event]) -> None:
        for event in events:
            self.append(event)

    def events(self, *kinds: EventKind) -> list[Event]:
        """The events kept in memory, oldest first, of the given kinds (all if none)."""
        with self._lock:
            kept = list(self._events)
        return [e for e in kept if not kinds or e.KIND in kinds]

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events())

    def __len__(self) -> int:
        with self._lock:
            return len(self._events)
