"""The stack's observer agent, hosted in its hub: the model's observers beside the data.

The hub (:mod:`robot.launcher.router`) routes every sample of the stack, so an
:class:`observers.agent.ObserverAgent` in its process receives them without another
network hop, and a supervisor of the stack (``mbd supervise --observers robot-stack``)
gets only the changes of the observation atoms on ``robot/observers/changes``
(:data:`robot.keys.OBSERVERS_PREFIX`).  The observers are the stack's model's,
narrowed to the stack's own processes (:func:`robot.predictions.observers_for_stack`)
exactly as a supervisor narrows them; the model is read and the observers imported
only when a supervisor first attaches.
"""

from __future__ import annotations

import os
from typing import Any

from observers.agent import ObserverAgent
from robot.keys import OBSERVERS_PREFIX

__all__ = ["host_agent"]


def host_agent(session: Any, model_path: str | os.PathLike[str], endpoint: str) -> ObserverAgent:
    """Start the agent of ``model_path``'s observers on the hub's ``session`` (the stack on ``endpoint``)."""

    def load() -> Any:
        from mbd.models.reader import load_model

        return load_model(model_path)

    def narrow(model: Any) -> Any:
        from robot.predictions import observers_for_stack

        return observers_for_stack(model, endpoint)

    from mbd.repair.stack import STACK_ID_ENV
    from observers.processes import StackScope

    # the hub runs under the launcher, with the stack's id: count that stack's processes only
    stack_id = os.environ.get(STACK_ID_ENV)
    scope = StackScope(stack_id, frozenset({os.getppid()})) if stack_id else None
    agent = ObserverAgent(load, session, prefix=OBSERVERS_PREFIX, narrow=narrow, scope=scope)
    agent.start()
    return agent
