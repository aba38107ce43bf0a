"""The process-control interface the repair executor talks to.

A :class:`ProcessControl` runs and stops the processes of components.  The local
implementation (:mod:`mbd.repair.local_process`) runs them as child processes;
the robot stack's launcher serves the same interface over Zenoh queryables.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

__all__ = ["ComponentStatus", "ProcessControl"]


@dataclass(frozen=True)
class ComponentStatus:
    """What is known of one component's processes right now.

    ``state`` is one of ``"running"``, ``"stopped"`` (not started or stopped),
    ``"starting"`` (started, not yet ready), ``"exited"`` (died by itself) and
    ``"failed"`` (given up on).  ``pids`` are the live processes of its group,
    ``expected`` the number it should run.
    """

    component: str
    state: str
    pids: tuple[int, ...] = ()
    expected: int = 1
    exit_code: int | None = None
    detail: str = ""
    started_at: float | None = None


@runtime_checkable
class ProcessControl(Protocol):
    """Start, stop and inspect the components of a running system."""

    def components(self) -> Sequence[str]:
        """The components this controller can run."""
        ...

    def status(self, component: str) -> ComponentStatus:
        """The component's current status."""
        ...

    def start(self, component: str) -> ComponentStatus:
        """Start the component (no-op if it runs); returns at once, readiness is waited for apart."""
        ...

    def wait_ready(self, component: str, timeout: float) -> bool:
        """Wait until the component is ready (its readiness rule holds); False on timeout or exit."""
        ...

    def stop(self, component: str, timeout: float | None = None) -> ComponentStatus:
        """Stop it: SIGTERM to its group, wait ``timeout`` (its own stop timeout if None), SIGKILL."""
        ...
