"""The process observer: component x runs n processes (psutil).

Seed Section 6.3, rule "spawns n processes id" (the *Spawn processes* observer of
Section 6.5, which read the ``/proc`` file system; here psutil).  A component's
processes are found by a regular expression searched in each process's command
line (arguments joined by single spaces) or in its name: the ``pattern``
attribute, else the pattern of the component's ``<launch>`` command
(:func:`mbd.repair.launch.command_pattern`).  Yields ``correct_processes(x)``.

Several stacks may run on one host (two robots, a demo beside a test).  A monitor
given the stack it watches (:class:`StackScope`: the stack id its launcher puts in
the environment of every process it starts, :data:`mbd.repair.stack.STACK_ID_ENV`,
and the launcher's pid) counts, for a component the model launches, only the
matching processes of that stack: those whose environment carries the stack id,
and the descendants of the launcher.  A component the model names but does not
launch is matched by command line alone, leaving out processes another stack's
launcher started; when the matches belong to more than one stack or session the
count is ambiguous and the observer says so once (a warning on stderr, and in
``mbd validate``).

A supervisor on another host cannot see the robot's process table: with
``status-key`` the observer reads the counts the robot's launcher publishes
there instead (JSON ``{"components": {"x": {"processes": n, ...}}}``), and the
reading is unknown while no status newer than :data:`STALE_PERIODS` periods
(and at least :data:`STALE_SECONDS`) has come.
"""

from __future__ import annotations

import json
import logging
import os
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Sequence

import psutil

from mbd.errors import MbdError, ModelError
from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer
from mbd.repair.launch import command_pattern, parse_launch_specs
from mbd.repair.stack import STACK_ID_ENV, StackIdentity

__all__ = [
    "ProcessObserver",
    "ProcessInfo",
    "ProcessTable",
    "StackScope",
    "PROCESS_TABLE",
    "launch_pattern",
    "MatchingProcesses",
    "STALE_PERIODS",
    "STALE_SECONDS",
]

_log = logging.getLogger(__name__)

#: A published status older than this many observer periods is no reading ...
STALE_PERIODS = 4
#: ... nor one older than this many seconds (a launcher on a loaded machine publishes late).
STALE_SECONDS = 6.0


def launch_pattern(model: Model | None, component: str) -> str | None:
    """The pattern of the command the model's ``<launch>`` gives ``component``; None without one."""
    if model is None:
        return None
    try:
        specs = parse_launch_specs(model)
    except MbdError as problem:
        raise ModelError(problem.message, problem.source, problem.line) from None
    for spec in specs:
        if spec.component == component:
            return command_pattern(spec.argv)
    return None


@dataclass(frozen=True)
class ProcessInfo:
    """One live process as the table saw it: its parent, its session and the stack id in
    its environment (None: none, or not readable)."""

    pid: int
    name: str
    cmdline: str
    ppid: int = 0
    session: int = 0
    stack: str | None = None


@dataclass(frozen=True)
class StackScope:
    """The processes of one stack on this host: the environment of each carries
    ``stack_id``, or it carries no stack id and descends from one of ``roots`` (the launcher's pid)."""

    stack_id: str | None = None
    roots: frozenset[int] = frozenset()
    #: The stack runs on another host: process counts come from its launcher's table on this key.
    status_key: str | None = None

    @classmethod
    def of(cls, identity: StackIdentity, launcher: str = "robot/launcher") -> StackScope:
        """The scope of the stack ``identity`` names; on another host, its launcher's
        published process table (``<launcher>/processes``)."""
        if not identity.on_this_host():
            return cls(identity.stack_id, status_key=f"{launcher}/processes")
        return cls(identity.stack_id, frozenset({identity.pid}) if identity.pid > 0 else frozenset())

    def owns(self, info: ProcessInfo, parents: Mapping[int, int]) -> bool:
        """``info`` is one of the stack's processes (``parents``: pid -> parent pid of the table).

        A process marked with another stack's id is never ours, even under our launcher
        (several stacks started by one process)."""
        if info.stack is not None:
            return info.stack == self.stack_id
        if not self.roots:
            return False
        pid = info.ppid
        for _ in range(64):  # a process tree is never that deep; a cycle of stale entries ends here
            if pid in self.roots:
                return True
            if pid <= 1:
                return False
            pid = parents.get(pid, 0)
        return False


class ProcessTable:
    """A snapshot of the live processes, shared by every observer in a process.

    Observers that scan within ``max_age`` seconds of each other share one scan.
    A scan lists the pids (cheap) and reads the name and command line only of
    processes it has not seen before, or saw while they were younger than
    ``young`` seconds (a child between ``fork`` and ``exec`` still shows its
    parent's command line); reading every command line every time cost tens of
    milliseconds per scan on a machine with a hundred processes.  Zombies (killed
    but not yet reaped) are left out by the observers that match a process
    (:meth:`alive`), so the status of only those is read; the calling process
    itself is left out.
    """

    def __init__(self, max_age: float = 0.1, young: float = 2.0) -> None:
        self.max_age = max_age
        self.young = young
        self._lock = threading.Lock()
        self._taken = float("-inf")
        self._processes: tuple[ProcessInfo, ...] = ()
        self._known: dict[int, tuple[float, ProcessInfo]] = {}  # pid -> (created, info) read when old enough

    def snapshot(self) -> tuple[ProcessInfo, ...]:
        with self._lock:
            now = time.monotonic()
            if now - self._taken > self.max_age:
                self._processes = tuple(self._scan())
                self._taken = time.monotonic()
            return self._processes

    def _scan(self) -> list[ProcessInfo]:
        me = os.getpid()
        known = self._known
        found: list[ProcessInfo] = []
        pids = psutil.pids()
        alive = set(pids)
        for pid in [p for p in known if p not in alive]:
            del known[pid]
        wall = time.time()
        for pid in pids:
            if pid == me:
                continue
            cached = known.get(pid)
            if cached is not None:
                found.append(cached[1])
                continue
            try:
                process = psutil.Process(pid)
                with process.oneshot():
                    created = process.create_time()
                    name, cmdline, ppid = process.name() or "", " ".join(process.cmdline() or []), process.ppid()
                stack = _stack_of(process)
                session = os.getsid(pid)
                info = ProcessInfo(pid, name, cmdline, ppid, session, stack)
            except (
                psutil.NoSuchProcess,
                psutil.AccessDenied,
                psutil.ZombieProcess,
                ProcessLookupError,
                PermissionError,
            ):
                continue
            if wall - created >= self.young:
                known[pid] = (created, info)
            found.append(info)
        return found

    def parents(self, snapshot: Sequence[ProcessInfo]) -> dict[int, int]:
        """pid -> parent pid of a snapshot."""
        return {info.pid: info.ppid for info in snapshot}

    @staticmethod
    def alive(pid: int) -> bool:
        """The process exists and is not a zombie (``/proc/PID/stat`` where there is one)."""
        try:
            with open(f"/proc/{pid}/stat", "rb") as handle:
                stat = handle.read()
        except FileNotFoundError:
            return False
        except OSError:
            try:
                return bool(psutil.Process(pid).status() != psutil.STATUS_ZOMBIE)
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                return False
        close = stat.rfind(b")")
        return stat[close + 2 : close + 3] not in (b"Z", b"X", b"")


def _stack_of(process: psutil.Process) -> str | None:
    """The stack id in a process's environment; None without one or when it cannot be read."""
    try:
        return process.environ().get(STACK_ID_ENV) or None
    except (psutil.AccessDenied, psutil.ZombieProcess, psutil.NoSuchProcess, OSError):
        # a kernel thread's environment cannot be read (ESRCH): it has none, and is no
        # less worth remembering than any other process (else every scan reads it again)
        return None


#: The table every process and resources observer shares.
PROCESS_TABLE = ProcessTable()


class MatchingProcesses:
    """Which processes belong to a component: ``pattern`` and ``match`` attributes, and the
    stack watched (:meth:`use_stack`)."""

    def __init__(self, observer: Observer, component: str) -> None:
        launched = launch_pattern(observer.model, component)
        source = observer.optional("pattern") or launched
        if source is None:
            raise observer.error(
                f'<observer kind={observer.kind!r}> needs pattern="...": the model has no <launch> for {component}'
            )
        try:
            self.pattern = re.compile(source)
        except re.error as problem:
            raise observer.error(f"pattern={source!r} is not a regular expression: {problem}") from None
        self.match = observer.choice("match", ("cmdline", "name"))
        self.component = component
        #: The model launches the component: within a stack scope, only the stack's processes count.
        self.launched = launched is not None
        self.scope: StackScope | None = None
        #: Why the last count was ambiguous (the matches belong to several stacks or sessions), or None.
        self.ambiguous: str | None = None
        # pid -> (the command line or name matched, whether it matched): a process's
        # command line does not change once read, so each is matched once
        self._matched: dict[int, tuple[str, bool]] = {}

    def use_stack(self, scope: StackScope | None) -> None:
        """Count the processes of this stack only (None: every matching process on the host)."""
        self.scope = scope

    def pids(self, table: ProcessTable = PROCESS_TABLE) -> list[int]:
        search = self.pattern.search
        by_name = self.match == "name"
        matched = self._matched
        snapshot = table.snapshot()
        if len(matched) > 2 * len(snapshot) + 64:
            live = {info.pid for info in snapshot}
            for pid in [p for p in matched if p not in live]:
                del matched[pid]
        found: list[ProcessInfo] = []
        for info in snapshot:
            text = info.name if by_name else info.cmdline
            cached = matched.get(info.pid)
            if cached is None or cached[0] is not text:
                cached = matched[info.pid] = (text, search(text) is not None)
            if cached[1]:
                found.append(info)
        scope = self.scope
        if scope is not None and self.launched:
            parents = table.parents(snapshot)
            found = [info for info in found if scope.owns(info, parents)]
        elif scope is not None:  # another stack's launcher started these: never ours
            found = [info for info in found if info.stack is None or info.stack == scope.stack_id]
        found = [info for info in found if table.alive(info.pid)]
        self.ambiguous = None if scope is not None and self.launched else self._ambiguity(found)
        return [info.pid for info in found]

    def _ambiguity(self, found: Sequence[ProcessInfo]) -> str | None:
        groups = {f"stack {info.stack}" if info.stack else f"session {info.session}" for info in found}
        if len(groups) < 2:
            return None
        return (
            f"processes of {len(groups)} stacks or sessions match the pattern of {self.component}"
            f" ({', '.join(sorted(groups))}): the count of its processes is ambiguous"
        )


_last_status: tuple[bytes, Any] = (b"", None)


def _decoded_status(payload: bytes) -> Any:
    """A launcher's status decoded; every process observer reads the same sample, so the
    last one decoded is reused (the bytes compared, not decoded again per component)."""
    global _last_status
    last = _last_status
    if payload == last[0]:
        return last[1]
    decoded = json.loads(payload)
    _last_status = (payload, decoded)
    return decoded


class ProcessObserver(Observer):
    """``<observer kind="processes" component="x" [pattern=".."] [count="n"] [status-key="k"]/>``."""

    kind: ClassVar[str] = "processes"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {"component", "pattern", "match", "count", "period-ms", "status-key"}
    )

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.component = self.component_name()
        self.matcher = MatchingProcesses(self, self.component)
        declared = None
        if model is not None and self.component in model.components:
            declared = model.components[self.component].processes
        self.count = self.integer("count", declared if declared is not None else 1, minimum=0)
        self.period = self.number("period-ms", 500.0, positive=True) / 1000.0
        self.atoms = self.single_atom(f"correct_processes({self.component})")
        self.last_scan: float | None = None
        self.running: list[int] = []
        self.status_key = self.optional("status-key")
        self.reported: tuple[float, int] | None = None  # (received at, processes)
        self._fresh = False  # a count arrived since the last reading
        self._said: str | None = None  # the ambiguity last said

    def needs_session(self) -> bool:
        """Only to read the counts a launcher publishes (``status-key``)."""
        return self.status_key is not None

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        self.last_scan = None
        self.reported = None
        self._fresh = False
        if self.status_key is not None and session is not None:
            self.subscribe(session, self.status_key, "status", lambda sample: sample.payload.to_bytes())

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        if kind != "status":
            return
        try:
            entry = _decoded_status(payload)["components"][self.component]
            self.reported = (at, int(entry["processes"]))
            self._fresh = True
        except (ValueError, KeyError, TypeError):
            pass  # a malformed status, or one without this component: no reading

    def use_stack(self, scope: StackScope | None) -> None:
        """Count the processes of this stack only (before :meth:`setup`)."""
        self.matcher.use_stack(scope)
        if scope is not None and scope.status_key is not None and self.optional("status-key") is None:
            self.status_key = scope.status_key

    def scan(self) -> list[int]:
        """The pids of the component's processes now (one reading); says once when the count is ambiguous."""
        pids = self.matcher.pids()
        ambiguous = self.matcher.ambiguous
        if ambiguous is not None and ambiguous != self._said:
            _log.warning("%s", ambiguous)
        self._said = ambiguous
        return pids

    def read(self, now: float) -> Mapping[str, bool | None]:
        # a published count is read when it arrives (the launcher already waited its period),
        # the process table once a period
        fresh, self._fresh = self._fresh, False
        if self.last_scan is not None and now < self.last_scan + self.period and not fresh:
            return {}
        self.last_scan = now
        verdict: bool | None
        if self.status_key is not None:
            fresh = self.reported is not None and now - self.reported[0] <= max(
                STALE_SECONDS, STALE_PERIODS * self.period
            )
            verdict = self.reported[1] == self.count if fresh and self.reported is not None else None
            return {atom: verdict for atom in self.atoms}
        self.running = self.scan()
        verdict = len(self.running) == self.count
        return {atom: verdict for atom in self.atoms}

    def latency(self) -> float:
        """The process table is read once a period."""
        return self.period

    def next_change(self, now: float) -> float:
        return self.last_scan + self.period if self.last_scan is not None else float("-inf")
