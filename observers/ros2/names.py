"""ROS 2 names on Zenoh (rmw_zenoh): liveliness token keys, data keys, type names.

The wire format is rmw_zenoh's (its design notes, ``docs/design.md``): every entity of
the ROS graph declares a liveliness token under the hermetic prefix ``@ros2_lv``::

    @ros2_lv/<domain>/<session>/<node id>/<entity id>/<kind>/<enclave>/<namespace>/<node>
        [/<topic or service>/<DDS type name>/<type hash>/<qos>]

with every ``/`` inside a name mangled to ``%`` (an empty enclave or namespace is a
lone ``%``); the data of a topic or service travels on
``<domain>/<name without its leading slash>/<DDS type name>/<type hash>``.  Type names
are written ``pkg/msg/Name`` in ROS and ``pkg::msg::dds_::Name_`` on the wire; type
hashes are REP-2016's ``RIHS01_<sha256 hex>``.

This module is pure string work: :func:`parse_token` and :func:`token_key` are
inverses of each other (a property test checks it), and nothing here opens a session.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "LIVELINESS_PREFIX",
    "KINDS",
    "NODE",
    "PUBLISHER",
    "SUBSCRIPTION",
    "SERVICE",
    "CLIENT",
    "Token",
    "TokenError",
    "mangle",
    "unmangle",
    "parse_token",
    "token_key",
    "dds_type",
    "ros_type",
    "data_key",
    "qualified_name",
    "check_ros_name",
    "check_ros_type",
    "graph_selector",
    "default_qos",
]

#: The hermetic first chunk of every ROS 2 liveliness token (``**`` never matches it).
LIVELINESS_PREFIX = "@ros2_lv"
NODE = "NN"
PUBLISHER = "MP"
SUBSCRIPTION = "MS"
SERVICE = "SS"
CLIENT = "SC"
#: Token kinds and what they are.
KINDS = {NODE: "node", PUBLISHER: "publisher", SUBSCRIPTION: "subscription", SERVICE: "service", CLIENT: "client"}

_ROS_NAME = re.compile(r"^(/[A-Za-z_~][A-Za-z0-9_]*)+$|^/$")
_ROS_TYPE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(msg|srv|action)/([A-Za-z][A-Za-z0-9_]*)$")
_DDS_TYPE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)::(msg|srv|action)::dds_::([A-Za-z][A-Za-z0-9_]*)_$")


class TokenError(ValueError):
    """A key that is not a well-formed ROS 2 liveliness token (the message says why)."""


def mangle(name: str) -> str:
    """A name as one key chunk: every ``/`` becomes ``%``; an empty name is ``%``."""
    return name.replace("/", "%") if name else "%"


def unmangle(chunk: str) -> str:
    """The inverse of :func:`mangle` for names that start with ``/`` (``%`` is ``/``... or empty)."""
    return chunk.replace("%", "/")


def dds_type(ros: str) -> str:
    """``std_msgs/msg/String`` -> ``std_msgs::msg::dds_::String_``."""
    match = _ROS_TYPE.match(ros)
    if not match:
        raise ValueError(f"{ros!r} is not a ROS 2 type name (package/msg/Name)")
    package, sort, name = match.groups()
    return f"{package}::{sort}::dds_::{name}_"


def ros_type(dds: str) -> str:
    """``std_msgs::msg::dds_::String_`` -> ``std_msgs/msg/String``."""
    match = _DDS_TYPE.match(dds)
    if not match:
        raise ValueError(f"{dds!r} is not a DDS type name (package::msg::dds_::Name_)")
    package, sort, name = match.groups()
    return f"{package}/{sort}/{name}"


def check_ros_name(name: str, what: str = "name") -> str:
    """``name`` if it is a fully qualified ROS 2 name (``/ns/chatter``), else ValueError."""
    if not _ROS_NAME.match(name) or name == "/":
        raise ValueError(f"{what} {name!r} is not a fully qualified ROS 2 name (such as /ns/name)")
    return name


def check_ros_type(name: str) -> str:
    """``name`` if it is a ROS 2 type name (``sensor_msgs/msg/LaserScan``), else ValueError."""
    if not _ROS_TYPE.match(name):
        raise ValueError(f"{name!r} is not a ROS 2 type name (package/msg/Name)")
    return name


def qualified_name(namespace: str, name: str) -> str:
    """The fully qualified name of ``name`` in ``namespace`` (``/`` or ``''`` is the root)."""
    if name.startswith("/"):
        return name
    namespace = namespace.rstrip("/")
    return f"{namespace}/{name}"


def data_key(domain: int, name: str, type_name: str, type_hash: str) -> str:
    """The Zenoh key of topic or service ``name`` (``/scan``) of ROS type ``type_name``."""
    check_ros_name(name, "topic or service")
    return f"{domain}/{name.lstrip('/')}/{dds_type(type_name)}/{type_hash}"


def graph_selector(domain: int | None = None) -> str:
    """The key expression of every token of ``domain`` (every domain when None)."""
    return f"{LIVELINESS_PREFIX}/{'*' if domain is None else domain}/**"


def default_qos(depth: int = 10) -> str:
    """rmw_zenoh's QoS chunk for the default profile (reliable, volatile, keep last ``depth``)."""
    return f"::,{depth}:,:,:,,"


@dataclass(frozen=True)
class Token:
    """One ROS 2 liveliness token, decoded.

    ``namespace`` and ``node`` are as ROS writes them (``/robot1``, ``talker``; the root
    namespace is ``/``); ``name`` is the topic or service's fully qualified name
    (``/chatter``) and ``type`` its ROS type name, both empty for a node token.
    """

    domain: int
    session: str
    node_id: str
    entity_id: str
    kind: str
    enclave: str
    namespace: str
    node: str
    name: str = ""
    type: str = ""
    type_hash: str = ""
    qos: str = ""

    @property
    def node_name(self) -> str:
        """The node's fully qualified name (``/robot1/talker``)."""
        return qualified_name(self.namespace, self.node)

    @property
    def is_node(self) -> bool:
        return self.kind == NODE

    @property
    def node_key(self) -> tuple[int, str, str]:
        """What identifies the node an entity belongs to (domain, session, node id)."""
        return (self.domain, self.session, self.node_id)

    def data_key(self) -> str:
        """The Zenoh key of the entity's topic or service."""
        return data_key(self.domain, self.name, self.type, self.type_hash)


def _namespace(chunk: str) -> str:
    return "/" if chunk == "%" else unmangle(chunk)


def parse_token(key: str) -> Token:
    """The token of a liveliness key; :class:`TokenError` says what is wrong."""
    chunks = key.split("/")
    if not chunks or chunks[0] != LIVELINESS_PREFIX:
        raise TokenError(f"{key!r} does not start with {LIVELINESS_PREFIX}/")
    if len(chunks) < 9:
        raise TokenError(f"{key!r} has {len(chunks)} chunks, a ROS 2 token has at least 9")
    _, domain_text, session, node_id, entity_id, kind, enclave, namespace, node = chunks[:9]
    if not domain_text.isdigit():
        raise TokenError(f"{key!r}: domain {domain_text!r} is not a number")
    if kind not in KINDS:
        raise TokenError(f"{key!r}: kind {kind!r} is none of {', '.join(KINDS)}")
    base = dict(
        domain=int(domain_text),
        session=session,
        node_id=node_id,
        entity_id=entity_id,
        kind=kind,
        enclave="" if enclave == "%" else unmangle(enclave),
        namespace=_namespace(namespace),
        node=node,
    )
    if kind == NODE:
        if len(chunks) != 9:
            raise TokenError(f"{key!r}: a node token has 9 chunks")
        return Token(**base)  # type: ignore[arg-type]
    if len(chunks) != 13:
        raise TokenError(f"{key!r}: a {KINDS[kind]} token has 13 chunks")
    name_chunk, dds, type_hash, qos = chunks[9:]
    name = unmangle(name_chunk)
    try:
        check_ros_name(name, "topic or service")
        type_name = ros_type(dds)
    except ValueError as bad:
        raise TokenError(f"{key!r}: {bad}") from None
    return Token(**base, name=name, type=type_name, type_hash=type_hash, qos=qos)  # type: ignore[arg-type]


def token_key(token: Token) -> str:
    """The liveliness key of ``token`` (the inverse of :func:`parse_token`)."""
    namespace = "%" if token.namespace in ("", "/") else mangle(token.namespace)
    chunks = [
        LIVELINESS_PREFIX,
        str(token.domain),
        token.session,
        token.node_id,
        token.entity_id,
        token.kind,
        mangle(token.enclave),
        namespace,
        token.node,
    ]
    if token.kind != NODE:
        chunks += [mangle(token.name), dds_type(token.type), token.type_hash, token.qos or default_qos()]
    return "/".join(chunks)
