"""The observers of a model as the supervisor's observation source.

``mbd supervise`` finds its observations through the entry-point group
``mbd.observation_sources`` (mbd imports nothing from this package): the entry
``monitor`` names :func:`open_monitor`, which builds a
:class:`~mbd.observers.monitor.Monitor` from the model's ``<observer>`` elements and
sets it up on the supervisor's Zenoh session.  A monitor satisfies
:class:`mbd.supervision.source.ObservationSource`: ``step(now)`` evaluates,
``known()`` gives the known observations, ``settle_times()`` each atom's
reporting time (seed Section 6.3's observers with the grace and debounce of
docs/observers.md).
"""

from __future__ import annotations

from typing import Any

from mbd.models.model import Model
from mbd.observers.monitor import DEFAULT_TICK, Monitor
from mbd.observers.processes import StackScope
from mbd.repair.stack import StackIdentity

__all__ = ["open_monitor"]


def open_monitor(
    model: Model,
    session: Any,
    *,
    endpoint: str | None = None,
    tick: float = DEFAULT_TICK,
    stack: StackIdentity | None = None,
    launcher: str = "robot/launcher",
) -> Monitor:
    """A monitor of ``model``'s observers, set up on ``session`` (None: observers that need none).

    ``endpoint`` is the stack's Zenoh endpoint (unused here; sources that narrow their
    observers to one stack read it).  ``stack`` is the identity of the stack watched:
    its process observers count that stack's processes only (on another host, the
    table its launcher publishes under ``launcher``).
    """
    scope = StackScope.of(stack, launcher) if stack is not None else None
    monitor = Monitor(model, tick=tick, scope=scope)
    monitor.setup(session)
    return monitor
