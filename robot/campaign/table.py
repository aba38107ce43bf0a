"""Snapshots of the process table: which processes each component runs, read with psutil.

The stack's launcher starts every component as a child of its own process (the
``mbd robot`` process), in a session of its own; a component's processes are that
child and its descendants.  A child is matched to its component by its command line
against the model's ``<launch>`` command (:func:`mbd.repair.launch.command_pattern`).
A process is named by its pid and creation time, so a reused pid is a new process.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import psutil

from mbd.repair.launch import LaunchSpec, command_pattern

__all__ = ["Proc", "ProcessTable", "Snapshot", "changed"]


@dataclass(frozen=True)
class Proc:
    """One process: pid, creation time and whether it is stopped (SIGSTOP)."""

    pid: int
    created: float
    stopped: bool = False


Snapshot = Mapping[str, frozenset[Proc]]


def changed(before: Snapshot, after: Snapshot) -> set[str]:
    """The components that run a process in ``after`` they did not run in ``before`` (restarted)."""
    out: set[str] = set()
    for name, procs in after.items():
        old = {(p.pid, p.created) for p in before.get(name, frozenset())}
        if any((p.pid, p.created) not in old for p in procs):
            out.add(name)
    return out


class ProcessTable:
    """The processes under ``root`` (the launcher's pid), per component of ``specs``."""

    def __init__(self, root: int, specs: Sequence[LaunchSpec]) -> None:
        self.root = psutil.Process(root)
        self.patterns = [(s.component, re.compile(command_pattern(s.argv))) for s in specs]
        self.expected = {s.component: s.processes for s in specs}

    def snapshot(self) -> dict[str, frozenset[Proc]]:
        table: dict[str, set[Proc]] = {name: set() for name, _ in self.patterns}
        try:
            children = self.root.children()
        except psutil.NoSuchProcess:
            return {name: frozenset() for name in table}
        for child in children:
            try:
                line = " ".join(child.cmdline())
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                continue
            name = next((n for n, p in self.patterns if p.search(line)), None)
            if name is None:
                continue
            try:
                members = [child] + child.children(recursive=True)
            except psutil.NoSuchProcess:
                continue
            for proc in members:
                try:
                    with proc.oneshot():
                        status = proc.status()
                        if status == psutil.STATUS_ZOMBIE:
                            continue
                        table[name].add(Proc(proc.pid, proc.create_time(), status == psutil.STATUS_STOPPED))
                except psutil.NoSuchProcess:
                    continue
        return {name: frozenset(procs) for name, procs in table.items()}

    def problems(self, snapshot: Snapshot) -> list[str]:
        """What is wrong with the processes: a component running none, too many, or stopped ones."""
        found: list[str] = []
        for name, procs in snapshot.items():
            count = len(procs)
            if count != self.expected.get(name, 1):
                found.append(f"{name} runs {count} process(es), {self.expected.get(name, 1)} expected")
            if any(p.stopped for p in procs):
                found.append(f"{name} has a stopped process")
        return found
