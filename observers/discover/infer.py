"""From what a watch saw (:class:`~mbd.observers.discover.system.Seen`) to a discovered model.

- Each participant is a component, each topic with at least one publisher a
  connection, an output of every participant that publishes it.
- A topic's measured rate (:func:`mbd.observers.discover.rates.measure_rate`) gives its
  ``periodic`` observer (``calls`` for a call); a topic with too few samples gets no
  observer (its connection stays, unobserved).
- A participant with a liveliness token gets a ``liveliness`` observer; one whose
  process is identified on this host (:mod:`mbd.observers.discover.hosts`) a ``processes``
  observer.
- Data flow (known for ROS 2, where subscriptions are visible): the outputs of a
  participant that subscribes to a published topic are taken to be computed from it
  (SAM inputs, Definition 11), and the subscriber depends weakly on the topic's
  publishers.  These are guesses, marked so in the file.  A dependency that would close
  a cycle (the model forbids cycles) is left out and reported.
- A topic that is subscribed but published by nobody during the watch is no
  connection: an input nobody produces would explain every fault downstream of it
  (its ``ok`` atom is free), so it is listed in a comment instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import networkx as nx

from mbd.observers.discover.hosts import HostProcess, Identified, identify
from mbd.observers.discover.names import NameBook, model_name, shortest_unique_suffixes
from mbd.observers.discover.plain import chunks
from mbd.observers.discover.rates import Rate, measure_rate
from mbd.observers.discover.system import Participant, Seen, Topic

__all__ = ["Component", "Connection", "Dependency", "Discovered", "infer"]


@dataclass(frozen=True)
class Connection:
    """A connection of the discovered model."""

    name: str
    topic: Topic
    rate: Rate | None
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]


@dataclass(frozen=True)
class Component:
    """A component of the discovered model: its outputs, each with the inputs it is
    guessed to be computed from, and its process on this host (if identified)."""

    name: str
    participant: Participant
    outputs: tuple[tuple[str, tuple[str, ...]], ...]
    host: Identified


@dataclass(frozen=True)
class Dependency:
    component: str
    on: str
    strength: str = "weak"


@dataclass
class Discovered:
    """The discovered model, ready to be written (:mod:`mbd.observers.discover.writer`)."""

    name: str
    seen: Seen
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    dependencies: list[Dependency] = field(default_factory=list)
    cyclic: list[Dependency] = field(default_factory=list)
    unpublished: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)
    #: The ``domain`` to write on ROS 2 observers (None: they follow the domain in force).
    ros_domain_attribute: int | None = None


def _label_path(participant: Participant) -> tuple[str, ...]:
    return chunks(participant.ros_node or participant.label) or ("_",)


def infer(
    seen: Seen,
    *,
    name: str = "discovered",
    naming: Mapping[str, tuple[str, ...]] | None = None,
    processes: Sequence[HostProcess] = (),
) -> Discovered:
    """The model of ``seen``; ``naming`` gives a topic's chunks to name its connection
    after (default: its ROS 2 name's, else its key's); ``processes`` are this host's."""
    found = Discovered(name=name, seen=seen)
    book = NameBook()
    participants = sorted(seen.participants, key=lambda p: p.ros_node or p.label)
    paths = shortest_unique_suffixes([_label_path(p) for p in participants])
    component_names = {id(p): book.give(model_name(path)) for p, path in zip(participants, paths)}

    publishers: dict[str, list[str]] = {}
    subscribers: dict[str, list[str]] = {}
    for p in participants:
        for topic_id in p.publishes:
            publishers.setdefault(topic_id, []).append(component_names[id(p)])
        for topic_id in p.subscribes:
            subscribers.setdefault(topic_id, []).append(component_names[id(p)])

    connection_names: dict[str, str] = {}
    for topic_id in sorted(seen.topics):
        topic = seen.topics[topic_id]
        subs = tuple(sorted(set(subscribers.get(topic_id, ()))))
        pubs = tuple(sorted(set(publishers.get(topic_id, ()))))
        if not pubs:
            if subs:
                found.unpublished.append((topic.ros_topic or topic_id, subs))
            continue
        if naming is not None and topic_id in naming:
            path = naming[topic_id]
        else:
            path = chunks(topic.ros_topic or topic_id)
        cname = book.give(model_name(path))
        connection_names[topic_id] = cname
        found.connections.append(Connection(cname, topic, measure_rate(topic.arrivals), pubs, subs))
    for topic_id, readers in sorted(subscribers.items()):
        if topic_id not in seen.topics and not publishers.get(topic_id):
            found.unpublished.append((topic_id, tuple(sorted(set(readers)))))

    for p in participants:
        cname = component_names[id(p)]
        inputs = tuple(
            sorted(
                connection_names[t]
                for t in set(p.subscribes)
                if t in connection_names and cname not in publishers.get(t, ())
            )
        )
        outputs = tuple((connection_names[t], inputs) for t in sorted(set(p.publishes)) if t in connection_names)
        found.components.append(Component(cname, p, outputs, identify(p, cname, processes, seen.endpoint)))

    graph: nx.DiGraph = nx.DiGraph()
    graph.add_nodes_from(component_names.values())
    wanted = sorted(
        {
            (sub, pub)
            for topic_id, subs in subscribers.items()
            if topic_id in connection_names
            for sub in subs
            for pub in publishers.get(topic_id, ())
            if sub != pub
        }
    )
    for sub, pub in wanted:
        if nx.has_path(graph, pub, sub):
            found.cyclic.append(Dependency(sub, pub))
        else:
            graph.add_edge(sub, pub)
            found.dependencies.append(Dependency(sub, pub))
    return found
