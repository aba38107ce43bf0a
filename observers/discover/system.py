"""What a watch of a live system saw, before any model is made of it.

Both discoveries (plain Zenoh, :mod:`.plain`; ROS 2, :mod:`.ros`) reduce what they saw
to the same two things: *participants* (the future components: a liveliness token, a
key prefix, a ROS 2 node) with the topics each publishes and subscribes, and *topics*
(the future connections: a Zenoh key, or a ROS 2 topic with its type) with the arrival
times of their samples.  :mod:`.infer` makes the model from these alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

__all__ = ["Participant", "Topic", "Seen"]


@dataclass(frozen=True)
class Participant:
    """One future component.

    ``label`` is what it is called in the system (a token's key, a key prefix, a ROS 2
    node's full name), from which a model name is made; ``token`` the liveliness key
    expression that is present while it lives (None: no presence is known);
    ``ros_node`` the ROS 2 node's full name (``/ns/name``); ``publishes`` and
    ``subscribes`` the ids of the :class:`Topic` objects it produces and consumes.
    """

    label: str
    token: str | None = None
    ros_node: str | None = None
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Topic:
    """One future connection: ``id`` (its key, or its ROS 2 name), how it is observed,
    and the arrival times (monotonic seconds) of the samples seen on it.

    ``kind`` is ``event`` (published samples) or ``call`` (a queryable whose calls are
    announced on its ``@trace`` key); ``key`` the Zenoh key expression to observe
    (None for a ROS 2 topic, whose key the model derives from ``ros_topic`` and
    ``ros_type``).
    """

    id: str
    kind: str = "event"
    key: str | None = None
    ros_topic: str | None = None
    ros_type: str | None = None
    arrivals: tuple[float, ...] = ()


@dataclass(frozen=True)
class Seen:
    """A whole watch: participants, topics by id, and how it was watched."""

    participants: tuple[Participant, ...]
    topics: Mapping[str, Topic]
    endpoint: str
    duration: float
    ros_domain: int | None = None
    notes: tuple[str, ...] = field(default=())
