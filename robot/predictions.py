"""What the model predicts a software fault does to the observations, and per-stack observers.

Seed Section 6.2: ``not AB(x) and ok(e'1) and ... implies ok(e)`` for e in out(x),
e' in in(x, e).  A stopped (killed or deadlocked) component x stops every e in
out(x); every output whose ``in`` set holds a stopped connection stops too, and
so on downstream, because a service of this stack produces an output only while
those inputs are fresh.  :func:`predicted_observations` returns that closure as
the ``correct(e)`` and ``correct_processes(x)`` observations;
:func:`observers_for_stack` narrows the model's ``processes`` observers to the
processes of one stack (its endpoint is on their command lines), so stacks can
run side by side, and has its event observers read each sample as the JSON object
every event of the stack is (``payload="json"``): a sample that is not one makes
the observation unknown for a while, said once, rather than produced or stopped.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

from mbd.models.model import Model
from mbd.repair.stack import StackIdentity
from mbd.robot.keys import PROCESSES_KEY

__all__ = [
    "stopped_connections",
    "predicted_observations",
    "observers_for_stack",
    "open_stack_monitor",
    "open_stack_monitor_here",
]


#: Observer kinds that count a connection's samples: on this stack they read each as JSON.
_JSON_KINDS = ("periodic", "calls", "conditional")


def stopped_connections(model: Model, component: str) -> set[str]:
    """The connections that stop when ``component`` stops producing."""
    stopped = {out.connection for out in model.components[component].outputs}
    changed = True
    while changed:
        changed = False
        for comp in model.components.values():
            for out in comp.outputs:
                if out.connection not in stopped and stopped.intersection(out.inputs):
                    stopped.add(out.connection)
                    changed = True
    return stopped


def predicted_observations(model: Model, kind: str, component: str) -> dict[str, bool]:
    """The SAM observations (``correct(e)``, ``correct_processes(x)``) after a software fault.

    ``kind`` is ``kill``, ``deadlock``, ``sigstop`` or ``spawn``.
    """
    sam = [c for c in model.components.values() if c.type is None]
    observations = {f"correct({e})": True for e in model.connections}
    observations.update({f"correct_processes({c.name})": True for c in sam})
    if kind in ("kill", "deadlock", "sigstop"):
        for connection in stopped_connections(model, component):
            observations[f"correct({connection})"] = False
    if kind in ("kill", "spawn"):
        observations[f"correct_processes({component})"] = False
    return observations


def observers_for_stack(model: Model, endpoint: str, remote: bool = False) -> Model:
    """A copy of ``model`` whose ``processes`` observers count only the processes of this stack.

    With ``remote`` (the stack runs on another host) they read the counts the
    stack's launcher publishes on :data:`mbd.robot.keys.PROCESSES_KEY` instead.
    """
    declarations = []
    for declaration in model.observers:
        if remote and declaration.attributes.get("kind") == "processes":
            declaration = dataclasses.replace(
                declaration, attributes={**declaration.attributes, "status-key": PROCESSES_KEY}
            )
        elif declaration.attributes.get("kind") in _JSON_KINDS and "payload" not in declaration.attributes:
            # every event of this stack is one JSON object: one that is not says nothing (unknown)
            declaration = dataclasses.replace(declaration, attributes={**declaration.attributes, "payload": "json"})
        elif declaration.attributes.get("kind") == "processes" and "pattern" not in declaration.attributes:
            module = declaration.attributes["component"].lower()
            pattern = rf"-m mbd\.robot\.services\.{re.escape(module)} --endpoint {re.escape(endpoint)}( |$)"
            declaration = dataclasses.replace(declaration, attributes={**declaration.attributes, "pattern": pattern})
        declarations.append(declaration)
    return dataclasses.replace(model, observers=declarations)


def open_stack_monitor(
    model: Model,
    session: Any,
    *,
    endpoint: str | None = None,
    tick: float = 0.05,
    stack: StackIdentity | None = None,
    launcher: str = "robot/launcher",
) -> Any:
    """The model's observers on the stack on ``endpoint`` (the entry point ``robot-stack``
    of ``mbd.observation_sources``).

    When the stack's hub hosts an observer agent of the same observers
    (robot/launcher/observing.py), its changes (:class:`mbd.observers.agent_source.AgentSource`);
    otherwise, or when it observes other observers, the observers run here
    (:func:`open_stack_monitor_here`), with the stack's ``stack`` identity narrowed to that
    stack's processes.
    """
    from mbd.observers.agent_source import attach_agent
    from mbd.robot.keys import OBSERVERS_PREFIX

    agent = attach_agent(model, session, prefix=OBSERVERS_PREFIX, tick=tick)
    if agent is not None:
        return agent
    return open_stack_monitor_here(model, session, endpoint=endpoint, tick=tick, stack=stack, launcher=launcher)


def open_stack_monitor_here(
    model: Model,
    session: Any,
    *,
    endpoint: str | None = None,
    tick: float = 0.05,
    stack: StackIdentity | None = None,
    launcher: str = "robot/launcher",
) -> Any:
    """The model's observers narrowed to the stack on ``endpoint``, set up on ``session`` in
    this process (the entry point ``robot-stack-here``); with the stack's ``stack``
    identity, to that stack's processes too."""
    from mbd.observers.monitor import Monitor
    from mbd.observers.processes import StackScope
    from mbd.robot.transport import stack_endpoint
    from mbd.security import is_loopback, parse_endpoint

    where = stack_endpoint(endpoint)
    remote = not is_loopback(parse_endpoint(where).host)  # another host: the launcher's counts
    scope = StackScope.of(stack, launcher) if stack is not None else None
    monitor = Monitor(observers_for_stack(model, where, remote=remote), tick=tick, scope=scope)
    monitor.setup(session)
    return monitor
