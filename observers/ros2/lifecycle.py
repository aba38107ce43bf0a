"""Managed (lifecycle) ROS 2 nodes: read the state and bring a node back up.

A managed node serves ``<node>/get_state`` (``lifecycle_msgs/srv/GetState``) and
``<node>/change_state`` (``lifecycle_msgs/srv/ChangeState``; transitions configure 1,
cleanup 2, activate 3, deactivate 4).  :func:`restart_managed` takes it from whatever
primary state it is in back to active the way nav2's lifecycle manager restarts a node:
deactivate (if active), cleanup (if inactive), configure, activate.  The service types
are registered from their definitions (:data:`mbd.observers.ros2.wire.SERVICES`).
"""

from __future__ import annotations

from typing import Any

from mbd.observers.ros2.participant import Participant, ServiceError

__all__ = ["TRANSITIONS", "STATES", "LifecycleError", "get_state", "change_state", "restart_managed"]

#: Transition ids by name (lifecycle_msgs/msg/Transition).
TRANSITIONS = {"configure": 1, "cleanup": 2, "activate": 3, "deactivate": 4}
#: Primary state ids by name (lifecycle_msgs/msg/State).
STATES = {1: "unconfigured", 2: "inactive", 3: "active", 4: "finalized"}


class LifecycleError(RuntimeError):
    """A managed node refused a transition or did not answer."""


def _client(participant: Participant, node: str, service: str, type_name: str) -> Any:
    return participant.client(f"{node}/{service}", type_name)


def get_state(participant: Participant, node: str, timeout: float = 2.0) -> str:
    """The primary state of ``node`` (``active``, ``inactive``, ...)."""
    from mbd.observers.ros2.wire import message

    client = _client(participant, node, "get_state", "lifecycle_msgs/srv/GetState")
    try:
        response = client.call(message("lifecycle_msgs/srv/GetState_Request"), timeout)
    except ServiceError as error:
        raise LifecycleError(str(error)) from None
    finally:
        client.close()
    return STATES.get(int(response.current_state.id), f"state {response.current_state.id}")


def change_state(participant: Participant, node: str, transition: str, timeout: float = 2.0) -> None:
    """Ask ``node`` for ``transition``; :class:`LifecycleError` when it refuses."""
    from mbd.observers.ros2.wire import message

    client = _client(participant, node, "change_state", "lifecycle_msgs/srv/ChangeState")
    request = message(
        "lifecycle_msgs/srv/ChangeState_Request",
        transition=message("lifecycle_msgs/msg/Transition", id=TRANSITIONS[transition], label=transition),
    )
    try:
        response = client.call(request, timeout)
    except ServiceError as error:
        raise LifecycleError(str(error)) from None
    finally:
        client.close()
    if not response.success:
        raise LifecycleError(f"{node} refused the transition {transition}")


def restart_managed(participant: Participant, node: str, timeout: float = 2.0) -> list[str]:
    """Bring ``node`` back to active through its lifecycle; the transitions taken."""
    state = get_state(participant, node, timeout)
    steps = {
        "active": ["deactivate", "cleanup", "configure", "activate"],
        "inactive": ["cleanup", "configure", "activate"],
        "unconfigured": ["configure", "activate"],
    }.get(state)
    if steps is None:
        raise LifecycleError(f"{node} is {state}: no transition leads back to active")
    for step in steps:
        change_state(participant, node, step, timeout)
    final = get_state(participant, node, timeout)
    if final != "active":
        raise LifecycleError(f"{node} is {final} after {', '.join(steps)}")
    return steps
