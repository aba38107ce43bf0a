"""The process observer: component x runs n processes (psutil).

Seed Section 6.3, rule "spawns n processes id" (the *Spawn processes* observer of
Section 6.5, which read the ``/proc`` file system; here psutil).  A component's
processes are found by a regular expression searched in each process's command
line (arguments joined by single spaces) or in its name: the ``pattern``
attribute, else the pattern of the component's ``<launch>`` command
(:func:`mbd.repair.launch.command_pattern`).  Yields ``correct_processes(x)``.
"""

from __future__ import annotations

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
]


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

    Scanning the process table costs milliseconds; observers that scan within
    ``max_age`` seconds of each other share one scan.  Zombies (killed but not yet
    reaped) and the calling process itself are left out.
    """

    def __init__(self, max_age: float = 0.1) -> None:
        self.max_age = max_age
        self._lock = threading.Lock()
        self._taken = float("-inf")
        self._processes: tuple[ProcessInfo, ...] = ()

    def snapshot(self) -> tuple[ProcessInfo, ...]:
        with self._lock:
            now = time.monotonic()
            if now - self._taken > self.max_age:
                self._processes = tuple(self._scan())
                self._taken = time.monotonic()
            return self._processes

    @staticmethod
    def _scan() -> list[ProcessInfo]:
        me = os.getpid()
        found: list[ProcessInfo] = []
        for process in psutil.process_iter(["pid", "name", "cmdline", "status"]):
            info = process.info
            if info["pid"] == me or info.get("status") == psutil.STATUS_ZOMBIE:
                continue
            cmdline = info.get("cmdline") or []
            found.append(ProcessInfo(info["pid"], info.get("name") or "", " ".join(cmdline)))
        return found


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

    def pids(self, table: ProcessTable = PROCESS_TABLE) -> list[int]:
        search = self.pattern.search
        if self.match == "name":
            return [p.pid for p in table.snapshot() if search(p.name)]
        return [p.pid for p in table.snapshot() if search(p.cmdline)]


class ProcessObserver(Observer):
    """``<observer kind="processes" component="x" [pattern=".."] [count="n"]/>``."""

    kind: ClassVar[str] = "processes"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {"component", "pattern", "match", "count", "period-ms"}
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

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        self.last_scan = None

    def scan(self) -> list[int]:
        """The pids of the component's processes now (one reading)."""
        return self.matcher.pids()

    def read(self, now: float) -> Mapping[str, bool | None]:
        if self.last_scan is not None and now < self.last_scan + self.period:
            return {}
        self.last_scan = now
        self.running = self.scan()
        verdict = len(self.running) == self.count
        return {atom: verdict for atom in self.atoms}

    def next_change(self, now: float) -> float:
        return self.last_scan + self.period if self.last_scan is not None else float("-inf")
