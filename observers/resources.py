"""The resources observer: CPU and memory of a component's processes within bounds.

Beyond the seed (Section 6.3 counts processes only): a component whose processes
run but spin at full CPU or leak memory is misbehaving too.  Yields
``correct_processes(x)``, so it refines the process observer's atom (the monitor
reports the conjunction of the two).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import psutil

from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer
from mbd.observers.processes import MatchingProcesses, StackScope

__all__ = ["ResourcesObserver", "ResourceSample"]


@dataclass(frozen=True)
class ResourceSample:
    """What a component's processes use: CPU (percent of one core, None until two
    samples spanned an interval), resident memory (MiB) and how many processes."""

    cpu_percent: float | None
    memory_mb: float
    processes: int


class ResourcesObserver(Observer):
    """``<observer kind="resources" component="x" cpu-percent="80" memory-mb="200"/>``."""

    kind: ClassVar[str] = "resources"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {"component", "pattern", "match", "cpu-percent", "memory-mb", "period-ms"}
    )

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.component = self.component_name()
        self.matcher = MatchingProcesses(self, self.component)
        self.cpu_limit = self.optional_number("cpu-percent", positive=True)
        self.memory_limit = self.optional_number("memory-mb", positive=True)
        if self.cpu_limit is None and self.memory_limit is None:
            raise self.error("<observer kind='resources'> needs cpu-percent or memory-mb (or both)")
        self.period = self.number("period-ms", 1000.0, positive=True) / 1000.0
        self.atoms = self.single_atom(f"correct_processes({self.component})")
        self.last_sample_at: float | None = None
        self.last: ResourceSample | None = None
        self._cpu_seconds: dict[int, float] = {}
        self._cpu_at: float | None = None

    def needs_session(self) -> bool:
        return False

    def use_stack(self, scope: StackScope | None) -> None:
        """Measure the processes of this stack only."""
        self.matcher.use_stack(scope)

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        self.last_sample_at = None

    def measure(self, now: float) -> ResourceSample:
        """Sample the component's processes (CPU over the time since the last sample)."""
        cpu_seconds: dict[int, float] = {}
        memory = 0
        for pid in self.matcher.pids():
            try:
                process = psutil.Process(pid)
                with process.oneshot():
                    times = process.cpu_times()
                    cpu_seconds[pid] = times.user + times.system
                    memory += process.memory_info().rss
            except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
                continue
        cpu_percent: float | None = None
        if self._cpu_at is not None and now > self._cpu_at:
            used = sum(
                seconds - self._cpu_seconds[pid] for pid, seconds in cpu_seconds.items() if pid in self._cpu_seconds
            )
            cpu_percent = 100.0 * max(used, 0.0) / (now - self._cpu_at)
        self._cpu_seconds, self._cpu_at = cpu_seconds, now
        return ResourceSample(cpu_percent, memory / 2**20, len(cpu_seconds))

    def read(self, now: float) -> Mapping[str, bool | None]:
        if self.last_sample_at is not None and now < self.last_sample_at + self.period:
            return {}
        self.last_sample_at = now
        sample = self.last = self.measure(now)
        verdict: bool | None
        if sample.processes == 0:
            verdict = None
        elif self.memory_limit is not None and sample.memory_mb > self.memory_limit:
            verdict = False
        elif self.cpu_limit is not None:
            if sample.cpu_percent is None:
                verdict = None
            else:
                verdict = sample.cpu_percent <= self.cpu_limit
        else:
            verdict = True
        return {atom: verdict for atom in self.atoms}

    def latency(self) -> float:
        """Sampled once a period."""
        return self.period

    def next_change(self, now: float) -> float:
        if self.last_sample_at is None:
            return float("-inf")
        return self.last_sample_at + self.period
