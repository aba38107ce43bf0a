"""ROS 2 over rmw_zenoh: components from the graph's nodes, connections from its topics.

The graph comes from :class:`mbd.observers.ros2.graph.Ros2Graph` (rmw_zenoh's liveliness
tokens, read with a liveliness get that may take the whole watch, beside it, and followed
by a liveliness subscriber); the rates
from a subscriber on the domain's data keys ``<domain>/**``.  Each node is a participant
named by its fully qualified name, present while a node token of that name exists
(:func:`mbd.observers.ros2.model.node_token_selector`: any session, so a restarted node
counts); it publishes and subscribes its topics by their ROS 2 names, each topic observed on
the data key of its publishers (the topic's name, DDS type and type hash,
:func:`mbd.observers.ros2.names.data_key`).  Services are not connections: rmw_zenoh does not
announce calls, so there is nothing to measure.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import TYPE_CHECKING, Any, Callable

from mbd.observers.discover.system import Participant, Seen, Topic
from mbd.observers.discover.watch import MAX_ARRIVALS, MAX_KEYS
from mbd.observers.ros2.graph import Graph, Ros2Graph
from mbd.observers.ros2.model import node_token_selector

if TYPE_CHECKING:
    import zenoh

__all__ = ["seen_of_graph", "watch_ros2"]


def seen_of_graph(graph: Graph, arrivals: dict[str, deque[float]], endpoint: str, duration: float) -> Seen:
    """What a ROS 2 watch saw: the graph's nodes and topics with the arrivals on their keys."""
    topics: dict[str, Topic] = {}
    participants = []
    for node in graph.nodes:
        for publisher in node.publishers:
            if publisher.name not in topics:
                times = tuple(sorted(arrivals.get(publisher.key, ())))
                topics[publisher.name] = Topic(
                    id=publisher.name,
                    kind="event",
                    key=publisher.key,
                    ros_topic=publisher.name,
                    ros_type=publisher.type,
                    arrivals=times,
                )
        participants.append(
            Participant(
                label=node.name,
                token=node_token_selector(graph.domain, node.name),
                ros_node=node.name,
                publishes=tuple(sorted({p.name for p in node.publishers})),
                subscribes=tuple(sorted({s.name for s in node.subscriptions})),
            )
        )
    notes = tuple(f"not a ROS 2 token: {m}" for m in graph.malformed)
    return Seen(tuple(participants), topics, endpoint, duration, graph.domain, notes)


def watch_ros2(
    session: Any,
    endpoint: str,
    duration: float,
    domain: int,
    *,
    clock: Callable[[], float] = time.monotonic,
    stop: threading.Event | None = None,
) -> tuple[Seen, None]:
    """Watch domain ``domain`` for ``duration`` seconds: its graph and its data keys' rates."""
    started = clock()
    arrivals: dict[str, deque[float]] = {}
    lock = threading.Lock()

    def on_data(sample: zenoh.Sample) -> None:
        key, at = str(sample.key_expr), clock()
        with lock:
            times = arrivals.get(key)
            if times is None:
                if len(arrivals) >= MAX_KEYS:
                    return
                times = arrivals[key] = deque(maxlen=MAX_ARRIVALS)
            times.append(at)

    subscriber = session.declare_subscriber(f"{domain}/**", on_data)
    graph = Ros2Graph(session, domain)

    def read() -> None:  # the get may take the whole watch on a loaded machine; it runs beside it
        try:
            graph.start(timeout=max(0.5, duration - 0.1))
        except Exception:  # the session closed under it: what was heard stays
            pass

    reader = threading.Thread(target=read, name="mbd-discover-graph", daemon=True)
    reader.start()
    try:
        (stop or threading.Event()).wait(max(0.0, duration - (clock() - started)))
        snapshot = graph.snapshot()
    finally:
        graph.close()
        try:
            subscriber.undeclare()
        except Exception:
            pass
    with lock:
        copied = {k: deque(v) for k, v in arrivals.items()}
    return seen_of_graph(snapshot, copied, endpoint, duration), None
