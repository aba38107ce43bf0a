"""The stack's observer agent, hosted in its hub: the model's observers beside the data.

The hub (:mod:`mbd.robot.launcher.router`) routes every sample of the stack, so an
:class:`mbd.observers.agent.ObserverAgent` in its process receives them without another
network hop, and a supervisor of the stack (``mbd supervise --observers robot-stack``)
gets only the changes of the observation atoms on ``robot/observers/changes``
(:data:`mbd.robot.keys.OBSERVERS_PREFIX`).  The observers are the stack's model's,
narrowed to the stack's own processes (:func:`mbd.robot.predictions.observers_for_stack`)
exactly as a supervisor narrows them; the model is read and the observers imported
only when a supervisor first attaches.

The process counts of the components the launcher starts are the launcher's own
(:func:`launcher_counted`): it publishes them on :data:`mbd.robot.keys.PROCESSES_KEY` while
someone subscribes, from one pass over the process table, so the hub does not read
the process table a second time.
"""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING, Any

from mbd.observers.agent import ObserverAgent
from mbd.robot.keys import OBSERVERS_PREFIX, PROCESSES_KEY

if TYPE_CHECKING:
    from mbd.models.model import Model

__all__ = ["host_agent", "launcher_counted"]


def launcher_counted(model: Model) -> Model:
    """A copy of ``model`` whose ``processes`` observers of the components its ``<launch>``
    starts read the launcher's counts (``status-key``) instead of the process table.

    Only observers that count a launched component's processes as the launcher does: no
    ``pattern``, ``match`` or ``status-key`` of their own."""
    from mbd.repair.launch import parse_launch_specs

    launched = {spec.component for spec in parse_launch_specs(model)}
    declarations = []
    for declaration in model.observers:
        attributes = declaration.attributes
        if (
            attributes.get("kind") == "processes"
            and attributes.get("component") in launched
            and not {"pattern", "match", "status-key"} & set(attributes)
        ):
            declaration = dataclasses.replace(declaration, attributes={**attributes, "status-key": PROCESSES_KEY})
        declarations.append(declaration)
    return dataclasses.replace(model, observers=declarations)


def host_agent(session: Any, model_path: str | os.PathLike[str], endpoint: str) -> ObserverAgent:
    """Start the agent of ``model_path``'s observers on the hub's ``session`` (the stack on ``endpoint``)."""

    def load() -> Any:
        from mbd.models.reader import load_model

        return load_model(model_path)

    def narrow(model: Any) -> Any:
        from mbd.robot.predictions import observers_for_stack

        return observers_for_stack(launcher_counted(model), endpoint)

    from mbd.observers.processes import StackScope
    from mbd.repair.stack import STACK_ID_ENV

    # the hub runs under the launcher, with the stack's id: count that stack's processes only
    stack_id = os.environ.get(STACK_ID_ENV)
    scope = StackScope(stack_id, frozenset({os.getppid()})) if stack_id else None
    agent = ObserverAgent(load, session, prefix=OBSERVERS_PREFIX, narrow=narrow, scope=scope)
    agent.start()
    return agent
