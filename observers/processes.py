"""The process observer: component x runs n processes (psutil).

Seed Section 6.3, rule "spawns n processes id" (the *Spawn processes* observer of
Section 6.5, which read the ``/proc`` file system; here psutil).  A component's
processes are found by a regular expression searched in each process's command
line (arguments joined by single spaces) or in its name: the ``pattern``
attribute, else the pattern of the component's ``<launch>`` command
(:func:`mbd.repair.launch.command_pattern`).  Yields ``correct_processes(x)``.

A supervisor on another host cannot see the robot's process table: with
``status-key`` the observer reads the counts the robot's launcher publishes
there instead (JSON ``{"components": {"x": {"processes": n, ...}}}``), and the
reading is unknown while no status newer than :data:`STALE_PERIODS` periods
(and at least :data:`STALE_SECONDS`) has come.
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import psutil

from mbd.errors import MbdError, ModelError
from mbd.models.model import Declaration, Model
from mbd.repair.launch import command_pattern, parse_launch_specs

from observers.observer import Clock, Observer

__all__ = [
    "ProcessObserver",
    "ProcessInfo",
    "ProcessTable",
    "PROCESS_TABLE",
    "launch_pattern",
    "MatchingProcesses",
    "STALE_PERIODS",
    "STALE_SECONDS",
]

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
    """One live process as the table saw it."""

    pid: int
    name: str
    cmdline: str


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
                    info = ProcessInfo(pid, process.name() or "", " ".join(process.cmdline() or []))
            except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
                continue
            if wall - created >= self.young:
                known[pid] = (created, info)
            found.append(info)
        return found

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


#: The table every process and resources observer shares.
PROCESS_TABLE = ProcessTable()


class MatchingProcesses:
    """Which processes belong to a component: ``pattern`` and ``match`` attributes."""

    def __init__(self, observer: Observer, component: str) -> None:
        source = observer.optional("pattern") or launch_pattern(observer.model, component)
        if source is None:
            raise observer.error(
                f"<observer kind={observer.kind!r}> needs pattern=\"...\": the model has no <launch> for {component}"
            )
        try:
            self.pattern = re.compile(source)
        except re.error as problem:
            raise observer.error(f"pattern={source!r} is not a regular expression: {problem}") from None
        self.match = observer.choice("match", ("cmdline", "name"))
        # pid -> (the command line or name matched, whether it matched): a process's
        # command line does not change once read, so each is matched once
        self._matched: dict[int, tuple[str, bool]] = {}

    def pids(self, table: ProcessTable = PROCESS_TABLE) -> list[int]:
        search = self.pattern.search
        by_name = self.match == "name"
        matched = self._matched
        snapshot = table.snapshot()
        if len(matched) > 2 * len(snapshot) + 64:
            live = {info.pid for info in snapshot}
            for pid in [p for p in matched if p not in live]:
                del matched[pid]
        found = []
        for info in snapshot:
            text = info.name if by_name else info.cmdline
            cached = matched.get(info.pid)
            if cached is None or cached[0] is not text:
                cached = matched[info.pid] = (text, search(text) is not None)
            if cached[1]:
                found.append(info.pid)
        return [pid for pid in found if table.alive(pid)]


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

    def needs_session(self) -> bool:
        """Only to read the counts a launcher publishes (``status-key``)."""
        return self.status_key is not None

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        self.last_scan = None
        self.reported = None
        if self.status_key is not None and session is not None:
            notify = self.notify
            self.own(session.declare_subscriber(self.status_key, lambda sample: notify("status", sample.payload.to_bytes())))

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        if kind != "status":
            return
        try:
            entry = json.loads(payload)["components"][self.component]
            self.reported = (at, int(entry["processes"]))
        except (ValueError, KeyError, TypeError):
            pass  # a malformed status, or one without this component: no reading

    def scan(self) -> list[int]:
        """The pids of the component's processes now (one reading)."""
        return self.matcher.pids()

    def read(self, now: float) -> Mapping[str, bool | None]:
        if self.last_scan is not None and now < self.last_scan + self.period:
            return {}
        self.last_scan = now
        verdict: bool | None
        if self.status_key is not None:
            fresh = self.reported is not None and now - self.reported[0] <= max(STALE_SECONDS, STALE_PERIODS * self.period)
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
