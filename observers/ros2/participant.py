"""A ROS 2 node as rmw_zenoh puts it on Zenoh, written without ROS.

:class:`Participant` declares the node's liveliness token, and for each publisher,
subscription, service server and client its entity token (:mod:`mbd.observers.ros2.names`);
it publishes CDR payloads with the rmw_zenoh attachment, answers service requests
(a Zenoh queryable on the service's key; the request is a Zenoh get whose payload is
the CDR request) and calls services.  The supervisor uses it to publish on
``/diagnostics`` and to call lifecycle services; the example nodes and the tests are
made of it.
"""

from __future__ import annotations

import itertools
import threading
import time
from typing import TYPE_CHECKING, Any, Callable

from mbd.observers.ros2.names import (
    CLIENT,
    NODE,
    PUBLISHER,
    SERVICE,
    SUBSCRIPTION,
    Token,
    check_ros_name,
    data_key,
    default_qos,
    qualified_name,
    token_key,
)
from mbd.observers.ros2.wire import Attachment, deserialize, new_gid, serialize, type_hash

if TYPE_CHECKING:
    import zenoh

__all__ = ["Participant", "Publisher", "Client", "split_node_name", "ServiceError"]


class ServiceError(RuntimeError):
    """A service call that got no answer (or an error reply)."""


def split_node_name(name: str) -> tuple[str, str]:
    """``/robot1/talker`` -> (``/robot1``, ``talker``); ``/talker`` -> (``/``, ``talker``)."""
    check_ros_name(name, "node")
    namespace, _, node = name.rpartition("/")
    return namespace or "/", node


class Publisher:
    """A publisher of one topic: :meth:`publish` sends a message with its attachment."""

    def __init__(self, participant: Participant, topic: str, type_name: str, depth: int) -> None:
        self.topic = qualified_name(participant.namespace, topic)
        self.type = type_name
        self.type_hash = type_hash(type_name)
        self.key = data_key(participant.domain, self.topic, type_name, self.type_hash)
        self.gid = new_gid()
        self.sequence = 0
        self._lock = threading.Lock()
        self._publisher = participant.session.declare_publisher(self.key)
        self._token = participant._declare_token(PUBLISHER, self.topic, type_name, self.type_hash, depth)

    def publish(self, msg: Any, stamp_ns: int | None = None) -> int:
        """Publish ``msg``; returns its sequence number (the first is 1)."""
        payload = serialize(msg, self.type)
        with self._lock:
            self.sequence += 1
            sequence = self.sequence
        attachment = Attachment(sequence, time.time_ns() if stamp_ns is None else stamp_ns, self.gid)
        self._publisher.put(payload, attachment=attachment.encode())
        return sequence

    def close(self) -> None:
        for declared in (self._token, self._publisher):
            try:
                declared.undeclare()
            except Exception:
                pass


class Client:
    """A client of one service: :meth:`call` sends a request and waits for the response."""

    def __init__(self, participant: Participant, service: str, type_name: str) -> None:
        self.participant = participant
        self.service = qualified_name(participant.namespace, service)
        self.type = type_name
        self.type_hash = type_hash(type_name)
        self.key = data_key(participant.domain, self.service, type_name, self.type_hash)
        self.gid = new_gid()
        self.sequence = 0
        self._token = participant._declare_token(CLIENT, self.service, type_name, self.type_hash, 10)

    def call(self, request: Any, timeout: float = 1.0) -> Any:
        """The response to ``request``; :class:`ServiceError` when none comes in ``timeout`` s."""
        self.sequence += 1
        attachment = Attachment(self.sequence, time.time_ns(), self.gid).encode()
        replies = self.participant.session.get(
            self.key,
            payload=serialize(request, f"{self.type}_Request"),
            attachment=attachment,
            timeout=timeout,
        )
        for reply in replies:
            sample = getattr(reply, "ok", None)
            if sample is not None:
                return deserialize(sample.payload.to_bytes(), f"{self.type}_Response")
            raise ServiceError(f"{self.service} answered with an error")
        raise ServiceError(f"{self.service} did not answer within {timeout:g} s")

    def close(self) -> None:
        try:
            self._token.undeclare()
        except Exception:
            pass


class Participant:
    """One ROS 2 node on a Zenoh session (``name`` fully qualified: ``/ns/node``)."""

    _node_ids = itertools.count()

    def __init__(self, session: Any, name: str, domain: int = 0, enclave: str = "") -> None:
        self.session = session
        self.domain = domain
        self.name = name
        self.namespace, self.node = split_node_name(name)
        self.enclave = enclave
        self.session_id = str(session.zid())
        self.node_id = str(next(Participant._node_ids))
        self._entity_ids = itertools.count(int(self.node_id) * 1000 + 1)
        self._declared: list[Any] = []
        self._closables: list[Any] = []
        self._declared.append(self._declare_token(NODE))

    def token(self, kind: str, name: str = "", type_name: str = "", hash_: str = "", depth: int = 10) -> Token:
        """The token of an entity of this node."""
        entity = self.node_id if kind == NODE else str(next(self._entity_ids))
        return Token(
            domain=self.domain,
            session=self.session_id,
            node_id=self.node_id,
            entity_id=entity,
            kind=kind,
            enclave=self.enclave,
            namespace=self.namespace,
            node=self.node,
            name=name,
            type=type_name,
            type_hash=hash_,
            qos="" if kind == NODE else default_qos(depth),
        )

    def _declare_token(self, kind: str, name: str = "", type_name: str = "", hash_: str = "", depth: int = 10) -> Any:
        return self.session.liveliness().declare_token(token_key(self.token(kind, name, type_name, hash_, depth)))

    def publisher(self, topic: str, type_name: str, depth: int = 10) -> Publisher:
        """A publisher of ``topic`` (relative names are in the node's namespace)."""
        publisher = Publisher(self, topic, type_name, depth)
        self._closables.append(publisher)
        return publisher

    def subscription(
        self, topic: str, type_name: str, callback: Callable[[Any, Attachment | None], None], depth: int = 10
    ) -> None:
        """Call ``callback(message, attachment)`` for every sample of ``topic`` (on a Zenoh thread)."""
        topic = qualified_name(self.namespace, topic)
        hash_ = type_hash(type_name)

        def on_sample(sample: zenoh.Sample) -> None:
            attachment = None
            if sample.attachment is not None:
                try:
                    attachment = Attachment.decode(sample.attachment.to_bytes())
                except ValueError:
                    attachment = None
            callback(deserialize(sample.payload.to_bytes(), type_name), attachment)

        self._declared.append(
            self.session.declare_subscriber(data_key(self.domain, topic, type_name, hash_), on_sample)
        )
        self._declared.append(self._declare_token(SUBSCRIPTION, topic, type_name, hash_, depth))

    def service(self, service: str, type_name: str, handler: Callable[[Any], Any]) -> str:
        """Answer requests of ``service`` with ``handler(request) -> response``; returns the key."""
        service = qualified_name(self.namespace, service)
        hash_ = type_hash(type_name)
        key = data_key(self.domain, service, type_name, hash_)

        def on_query(query: Any) -> None:
            payload = query.payload
            try:
                request = deserialize(payload.to_bytes() if payload is not None else b"", f"{type_name}_Request")
                response = handler(request)
                data = serialize(response, f"{type_name}_Response")
            except Exception as error:  # a bad request gets an error reply, never a dead queryable
                query.reply_err(str(error))
                return
            attachment = query.attachment.to_bytes() if query.attachment is not None else None
            query.reply(key, data, attachment=attachment)

        self._declared.append(self.session.declare_queryable(key, on_query))
        self._declared.append(self._declare_token(SERVICE, service, type_name, hash_))
        return key

    def client(self, service: str, type_name: str) -> Client:
        client = Client(self, service, type_name)
        self._closables.append(client)
        return client

    def close(self) -> None:
        """Undeclare everything (the node disappears from the graph)."""
        for closable in reversed(self._closables):
            closable.close()
        for declared in reversed(self._declared):
            try:
                declared.undeclare()
            except Exception:
                pass
        self._closables.clear()
        self._declared.clear()
