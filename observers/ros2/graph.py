"""The ROS 2 graph as rmw_zenoh announces it: nodes and their topics and services.

Every ROS 2 entity declares a liveliness token while it exists
(:mod:`mbd.observers.ros2.names`).  :class:`Ros2Graph` reads the graph of one domain the
way a ROS tool that joins late does: it declares a liveliness subscriber on
``@ros2_lv/<domain>/**`` (put = appeared, delete = gone), then asks once with a
liveliness get for the tokens that already exist, and from then on follows the
subscriber.  :meth:`Ros2Graph.snapshot` gives an immutable :class:`Graph` at any time.

    graph = Ros2Graph(session, domain=0)
    graph.start(timeout=1.0)           # the get has answered
    for node in graph.snapshot().nodes:
        print(node.name, [p.name for p in node.publishers])
    graph.close()

:func:`read_graph` does the start, snapshot and close in one call.  Zenoh runs the
subscriber's callback on its own threads: the state is kept under a lock and
``on_change`` (if given) must not block or call Zenoh.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import zenoh

from mbd.observers.ros2.names import (
    CLIENT,
    NODE,
    PUBLISHER,
    SERVICE,
    SUBSCRIPTION,
    Token,
    TokenError,
    graph_selector,
    parse_token,
)

__all__ = ["Endpoint", "Node", "Graph", "Ros2Graph", "read_graph", "graph_from_tokens", "DEFAULT_TIMEOUT", "QUIET"]

#: Seconds the liveliness get waits for the tokens that exist.
DEFAULT_TIMEOUT = 1.0


@dataclass(frozen=True)
class Endpoint:
    """A publisher, subscription, service server or client of one node."""

    kind: str
    name: str
    type: str
    type_hash: str
    qos: str
    entity_id: str
    key: str

    def as_json(self) -> dict[str, str]:
        return {"name": self.name, "type": self.type, "type_hash": self.type_hash, "qos": self.qos, "key": self.key}


@dataclass(frozen=True)
class Node:
    """One node of the graph, by its fully qualified name (``/robot1/talker``)."""

    name: str
    namespace: str
    node: str
    enclave: str
    session: str
    node_id: str
    #: The node's own token was seen (False: only tokens of its entities were).
    announced: bool
    publishers: tuple[Endpoint, ...] = ()
    subscriptions: tuple[Endpoint, ...] = ()
    services: tuple[Endpoint, ...] = ()
    clients: tuple[Endpoint, ...] = ()

    def as_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "namespace": self.namespace,
            "enclave": self.enclave,
            "session": self.session,
            "node_id": self.node_id,
            "announced": self.announced,
            "publishers": [e.as_json() for e in self.publishers],
            "subscriptions": [e.as_json() for e in self.subscriptions],
            "services": [e.as_json() for e in self.services],
            "clients": [e.as_json() for e in self.clients],
        }


@dataclass(frozen=True)
class Graph:
    """The graph of one domain at one moment; nodes sorted by name."""

    domain: int
    nodes: tuple[Node, ...] = ()
    #: Liveliness keys under the prefix that are no ROS 2 token, with why.
    malformed: tuple[str, ...] = field(default=(), compare=False)

    def node(self, name: str) -> Node | None:
        """The node of that fully qualified name (the first, if several share it)."""
        for node in self.nodes:
            if node.name == name:
                return node
        return None

    def topics(self) -> dict[str, tuple[str, ...]]:
        """Every topic with a publisher or subscription, with its types."""
        return self._names((PUBLISHER, SUBSCRIPTION))

    def services(self) -> dict[str, tuple[str, ...]]:
        """Every service with a server or client, with its types."""
        return self._names((SERVICE, CLIENT))

    def _names(self, kinds: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
        found: dict[str, set[str]] = {}
        for endpoint in self.endpoints():
            if endpoint.kind in kinds:
                found.setdefault(endpoint.name, set()).add(endpoint.type)
        return {name: tuple(sorted(types)) for name, types in sorted(found.items())}

    def endpoints(self) -> Iterable[Endpoint]:
        for node in self.nodes:
            yield from node.publishers
            yield from node.subscriptions
            yield from node.services
            yield from node.clients

    def publishers_of(self, topic: str) -> tuple[str, ...]:
        """The names of the nodes that publish ``topic``."""
        return tuple(n.name for n in self.nodes if any(e.name == topic for e in n.publishers))

    def subscribers_of(self, topic: str) -> tuple[str, ...]:
        """The names of the nodes that subscribe to ``topic``."""
        return tuple(n.name for n in self.nodes if any(e.name == topic for e in n.subscriptions))

    def as_json(self) -> dict[str, Any]:
        return {
            "domain": self.domain,
            "nodes": [n.as_json() for n in self.nodes],
            "topics": {name: list(types) for name, types in self.topics().items()},
            "services": {name: list(types) for name, types in self.services().items()},
        }


_FIELDS = {PUBLISHER: "publishers", SUBSCRIPTION: "subscriptions", SERVICE: "services", CLIENT: "clients"}


def graph_from_tokens(domain: int, tokens: Iterable[Token], malformed: Iterable[str] = ()) -> Graph:
    """The graph the given tokens describe (tokens of other domains are left out)."""
    own: dict[tuple[int, str, str], Token] = {}
    entities: dict[tuple[int, str, str], dict[str, list[Endpoint]]] = {}
    first: dict[tuple[int, str, str], Token] = {}
    for token in tokens:
        if token.domain != domain:
            continue
        node_key = token.node_key
        first.setdefault(node_key, token)
        if token.kind == NODE:
            own[node_key] = token
            continue
        endpoint = Endpoint(
            kind=token.kind,
            name=token.name,
            type=token.type,
            type_hash=token.type_hash,
            qos=token.qos,
            entity_id=token.entity_id,
            key=token.data_key(),
        )
        entities.setdefault(node_key, {}).setdefault(_FIELDS[token.kind], []).append(endpoint)
    nodes: list[Node] = []
    for node_key, seen in first.items():
        source = own.get(node_key, seen)
        lists = entities.get(node_key, {})
        nodes.append(
            Node(
                name=source.node_name,
                namespace=source.namespace,
                node=source.node,
                enclave=source.enclave,
                session=source.session,
                node_id=source.node_id,
                announced=node_key in own,
                **{
                    f: tuple(sorted(lists.get(f, []), key=lambda e: (e.name, e.type, e.entity_id)))
                    for f in _FIELDS.values()
                },
            )
        )
    nodes.sort(key=lambda n: (n.name, n.session, n.node_id))
    return Graph(domain=domain, nodes=tuple(nodes), malformed=tuple(sorted(malformed)))


#: ``on_change(appeared, token)``: True when the token appeared, False when it went.
ChangeCallback = Callable[[bool, Token], None]


class Ros2Graph:
    """The live graph of one ROS 2 domain, read once and then followed."""

    def __init__(self, session: Any, domain: int = 0, on_change: ChangeCallback | None = None) -> None:
        if domain < 0:
            raise ValueError(f"domain {domain} is negative")
        self.session = session
        self.domain = domain
        self.on_change = on_change
        self._tokens: dict[str, Token] = {}
        self._malformed: dict[str, str] = {}
        self._gone_during_get: set[str] = set()
        self._getting = False
        self._lock = threading.Condition()
        self._subscriber: Any = None
        self._changed_at = time.monotonic()
        #: The liveliness get answered (its last reply came, or it timed out).
        self.answered = False

    # -- reading -------------------------------------------------------------

    def start(self, timeout: float = DEFAULT_TIMEOUT) -> Graph:
        """Follow the graph and read it once; returns the graph when the get is done."""
        selector = graph_selector(self.domain)
        liveliness = self.session.liveliness()
        with self._lock:
            self._getting = True
        if self._subscriber is None:
            self._subscriber = liveliness.declare_subscriber(selector, self._on_sample)
        replies = liveliness.get(selector, timeout=timeout)
        for reply in replies:
            try:
                sample = reply.ok
            except Exception:
                continue
            if sample is None:
                continue
            key = str(sample.key_expr)
            with self._lock:
                if key in self._gone_during_get:
                    continue
            self._appeared(key)
        with self._lock:
            self._getting = False
            self._gone_during_get.clear()
            self.answered = True
            self._lock.notify_all()
        return self.snapshot()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if sample.kind == zenoh.SampleKind.PUT:
            with self._lock:
                self._gone_during_get.discard(key)
            self._appeared(key)
        else:
            self._gone(key)

    def _appeared(self, key: str) -> None:
        try:
            token = parse_token(key)
        except TokenError as bad:
            with self._lock:
                self._malformed[key] = str(bad)
            return
        with self._lock:
            new = key not in self._tokens
            self._tokens[key] = token
            if new:
                self._changed_at = time.monotonic()
            self._lock.notify_all()
        if new and self.on_change is not None:
            self.on_change(True, token)

    def _gone(self, key: str) -> None:
        with self._lock:
            if self._getting:
                self._gone_during_get.add(key)
            token = self._tokens.pop(key, None)
            self._malformed.pop(key, None)
            self._changed_at = time.monotonic()
            self._lock.notify_all()
        if token is not None and self.on_change is not None:
            self.on_change(False, token)

    # -- queries -------------------------------------------------------------

    def tokens(self) -> list[Token]:
        """The tokens present now."""
        with self._lock:
            return list(self._tokens.values())

    def snapshot(self) -> Graph:
        """The graph now."""
        with self._lock:
            tokens = list(self._tokens.values())
            malformed = [f"{key}: {why}" for key, why in self._malformed.items()]
        return graph_from_tokens(self.domain, tokens, malformed)

    def settle(self, quiet: float, timeout: float) -> Graph:
        """The graph once no token came or went for ``quiet`` seconds (at most ``timeout``).

        A session that has just linked to a router may hear of some tokens only after
        its get was answered (the routing of a fresh peer settles): a one-shot read waits
        for the graph to be quiet.
        """
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                now = time.monotonic()
                if now - self._changed_at >= quiet or now >= deadline:
                    break
                self._lock.wait(min(deadline, self._changed_at + quiet) - now)
        return self.snapshot()

    def wait_until(self, predicate: Callable[[Graph], bool], timeout: float) -> Graph | None:
        """The first graph for which ``predicate`` holds, within ``timeout`` seconds (None: never)."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                graph = graph_from_tokens(self.domain, list(self._tokens.values()))
                if predicate(graph):
                    return graph
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._lock.wait(left)

    def close(self) -> None:
        """Stop following (the session stays open)."""
        subscriber, self._subscriber = self._subscriber, None
        if subscriber is not None:
            try:
                subscriber.undeclare()
            except Exception:  # the session may already be closed
                pass

    def __enter__(self) -> Ros2Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Seconds without a change after which a one-shot read takes the graph as complete.
QUIET = 0.2


def read_graph(session: Any, domain: int = 0, timeout: float = DEFAULT_TIMEOUT, quiet: float = QUIET) -> Graph:
    """The graph of ``domain``: one liveliness get, then what the subscriber hears until
    the graph was quiet for ``quiet`` seconds (at most ``timeout`` in all)."""
    started = time.monotonic()
    graph = Ros2Graph(session, domain)
    try:
        graph.start(timeout)
        return graph.settle(quiet, max(0.0, timeout - (time.monotonic() - started)))
    finally:
        graph.close()
