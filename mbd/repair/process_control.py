"""The process-control interface the repair executor talks to.

A :class:`ProcessControl` runs and stops the processes of components.  The local
implementation (:mod:`mbd.repair.local_process`) runs them as child processes;
a launcher serves the same interface over Zenoh queryables
(:mod:`mbd.repair.zenoh_server`) and :mod:`mbd.repair.zenoh_control` drives it
from elsewhere, so a local and a remote repair behave the same.

The components a control runs are *managed*: :meth:`ProcessControl.components`.
A component of the model the control does not run (a hardware component, the
environment) is never stopped or started; the planner
(:func:`mbd.repair.planner.plan_repair`) turns it into a hardware action or a
finding.

Hardware repair actions (seed Section 7.2: resetting a hung encoder) are carried
out by an :class:`ActionControl`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, Sequence, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.planner import RepairAction

__all__ = ["ActionControl", "BatchStop", "ComponentStatus", "ProcessControl", "ProcessState"]


class ProcessState(str, enum.Enum):
    """The state of a component's processes; the value is the ``state`` the launcher protocol
    carries (:mod:`mbd.repair.launcher_protocol`)."""

    #: Started and ready (its readiness rule held).
    RUNNING = "running"
    #: Not started, or stopped.
    STOPPED = "stopped"
    #: Started, not yet ready.
    STARTING = "starting"
    #: Died by itself.
    EXITED = "exited"
    #: Given up on (:meth:`ProcessControl.mark_failed`) until started again.
    FAILED = "failed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class ComponentStatus:
    """What is known of one component's processes right now.

    ``state`` is a :class:`ProcessState`; ``pids`` are the live processes of its
    group, ``expected`` the number it should run (its process count).
    """

    component: str
    state: ProcessState
    pids: tuple[int, ...] = ()
    expected: int = 1
    exit_code: int | None = None
    detail: str = ""
    started_at: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "state", ProcessState(self.state))  # its value ("running") is taken too

    @property
    def healthy(self) -> bool:
        """Running and with exactly its expected number of processes (the one place this is decided)."""
        return self.state is ProcessState.RUNNING and len(self.pids) == self.expected


@runtime_checkable
class ProcessControl(Protocol):
    """Start, stop and inspect the components of a running system."""

    def components(self) -> Sequence[str]:
        """The components this control runs (the managed components)."""
        ...

    def status(self, component: str) -> ComponentStatus:
        """The component's current status."""
        ...

    def statuses(self) -> Sequence[ComponentStatus]:
        """Every managed component's status, in :meth:`components` order (process counts included)."""
        ...

    def start(self, component: str) -> ComponentStatus:
        """Start the component (no-op if it runs); returns at once, readiness is waited for apart.

        A component marked failed is started all the same (the mark is cleared)."""
        ...

    def wait_ready(self, component: str, timeout: float) -> bool:
        """Wait until the component is ready (its readiness rule holds); False on timeout or exit."""
        ...

    def ready_timeout(self, component: str) -> float:
        """How long a start of this component may take to become ready (its launch description's)."""
        ...

    def stop(self, component: str, timeout: float | None = None) -> ComponentStatus:
        """Stop it: SIGTERM to its group, wait ``timeout`` (its own stop timeout if None), SIGKILL."""
        ...

    def mark_failed(self, component: str, detail: str) -> None:
        """Record that the component was given up on: state ``failed`` until it is started again."""
        ...


@runtime_checkable
class BatchStop(Protocol):
    """A process control that stops several components together (one stop wave of a repair)."""

    def stop_many(
        self, components: Sequence[str], timeouts: Sequence[float | None] | None = None
    ) -> list[ComponentStatus]:
        """Stop them together, each within its own timeout (its stop timeout if None); the statuses in order."""
        ...


@runtime_checkable
class ActionControl(Protocol):
    """Carries out hardware repair actions (``<action kind="query">`` of the model's ``<repair>``)."""

    def act(self, action: RepairAction, timeout: float) -> str:
        """Carry the action out; returns what was done.  Raises :class:`~mbd.errors.LauncherError` when it failed."""
        ...
