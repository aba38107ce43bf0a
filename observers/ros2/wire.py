"""ROS 2 messages on the wire of rmw_zenoh: CDR payloads, type hashes, attachments.

Messages are (de)serialized with ``rosbags`` (its type store of the ROS 2 distribution,
Jazzy by default), which also computes REP-2016 type hashes (``hash_rihs01``).  Types
the store lacks, such as the lifecycle services, are registered from their ``.msg``
text with :func:`register_msg`.  A service's hash is the hash of the type REP-2016
describes for it: ``pkg/srv/Name`` with the fields ``request_message``,
``response_message`` and ``event_message`` (:func:`register_service`).

Every published sample carries an attachment of 33 bytes (:class:`Attachment`): the
sequence number and the source timestamp (ns since the epoch), both int64
little-endian, then a length byte (16) and the publisher's GID.
"""

from __future__ import annotations

import os
import struct
import threading
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Attachment",
    "GID_SIZE",
    "typestore",
    "type_hash",
    "register_msg",
    "register_service",
    "serialize",
    "deserialize",
    "message",
    "new_gid",
    "missing_rosbags",
    "SERVICES",
    "ensure_type",
]

GID_SIZE = 16
_ATTACHMENT = struct.Struct("<qqB")
_lock = threading.Lock()
_store: Any = None


def missing_rosbags() -> str:
    """The line to print when rosbags (the ``ros2`` extra) cannot be imported."""
    from mbd.extras import missing_extra_message

    return missing_extra_message("ROS 2 support", "ros2", "rosbags")


def _need_rosbags() -> None:
    """Raise :class:`mbd.extras.MissingExtra` (one line, exit 2) when rosbags is not installed."""
    from mbd.extras import require

    require("rosbags.typesys", "ros2", "ROS 2 support")


def typestore() -> Any:
    """The process's type store: rosbags' ROS 2 Jazzy types plus those registered here."""
    global _store
    with _lock:
        if _store is None:
            _need_rosbags()
            from rosbags.typesys import Stores, get_typestore

            _store = get_typestore(Stores.ROS2_JAZZY)
        return _store


def register_msg(name: str, text: str) -> None:
    """Register message type ``name`` (``pkg/msg/Name``) from its ``.msg`` definition."""
    _need_rosbags()
    from rosbags.typesys import get_types_from_msg

    store = typestore()
    if name in store.fielddefs:
        return
    types = get_types_from_msg(text, name)
    with _lock:
        store.register(
            {
                _srv_name(key): (consts, [(f, _srv_desc(d)) for f, d in fields])
                for key, (consts, fields) in types.items()
            }
        )


def _srv_name(name: str) -> str:
    """rosbags writes a type of a ``srv`` folder ``pkg/srv/msg/Name``: ROS writes ``pkg/srv/Name``."""
    return name.replace("/srv/msg/", "/srv/")


def _srv_desc(desc: Any) -> Any:
    _need_rosbags()
    from rosbags.typesys.store import Nodetype  # type: ignore[attr-defined]

    node_type, detail = desc
    if node_type == Nodetype.NAME:
        return (node_type, _srv_name(detail))
    if node_type in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        inner, length = detail
        return (node_type, (_srv_desc(inner), length))
    return desc


def register_service(name: str, request: str, response: str) -> None:
    """Register service ``pkg/srv/Name``: its request, response, event and service types.

    ``request`` and ``response`` are the two halves of the ``.srv`` text.
    """
    store = typestore()
    if name in store.fielddefs:
        return
    register_msg(f"{name}_Request", request)
    register_msg(f"{name}_Response", response)
    short = name.rsplit("/", 1)[1]
    register_msg(
        f"{name}_Event",
        f"service_msgs/ServiceEventInfo info\n{short}_Request[<=1] request\n{short}_Response[<=1] response\n",
    )
    register_msg(
        name,
        f"{short}_Request request_message\n{short}_Response response_message\n{short}_Event event_message\n",
    )


#: Service types that rosbags' store lacks, by their ``.srv`` halves (request, response);
#: an empty half is ROS's placeholder field, as the ROS code generators write it.
_EMPTY = "uint8 structure_needs_at_least_one_member"
SERVICES: dict[str, tuple[str, str]] = {
    "lifecycle_msgs/srv/ChangeState": ("lifecycle_msgs/Transition transition", "bool success"),
    "lifecycle_msgs/srv/GetState": (_EMPTY, "lifecycle_msgs/State current_state"),
    "std_srvs/srv/Trigger": (_EMPTY, "bool success\nstring message"),
    "std_srvs/srv/Empty": (_EMPTY, _EMPTY),
    "std_srvs/srv/SetBool": ("bool data", "bool success\nstring message"),
    "example_interfaces/srv/AddTwoInts": ("int64 a\nint64 b", "int64 sum"),
}


def ensure_type(name: str) -> None:
    """Make ``name`` known to the store (a service of :data:`SERVICES` is registered);
    ValueError when it is no type of the store."""
    store = typestore()
    if name in store.fielddefs:
        return
    base = name.removesuffix("_Request").removesuffix("_Response").removesuffix("_Event")
    if base in SERVICES:
        register_service(base, *SERVICES[base])
        return
    raise ValueError(f"{name!r} is not a type the ROS 2 type store knows")


def type_hash(name: str) -> str:
    """REP-2016 hash of type ``name`` (``RIHS01_<64 hex>``)."""
    ensure_type(name)
    store = typestore()
    if name not in store.fielddefs:
        raise ValueError(f"{name!r} is not a type the ROS 2 type store knows")
    return str(store.hash_rihs01(name))


def message(type_name: str, /, **fields: Any) -> Any:
    """A message of type ``type_name``; missing fields take their zero value."""
    ensure_type(type_name)
    store = typestore()
    cls = store.types[type_name]
    values: dict[str, Any] = {}
    for field_name, desc in store.fielddefs[type_name][1]:
        values[field_name] = fields.pop(field_name) if field_name in fields else _zero(store, desc)
    if fields:
        raise ValueError(f"{type_name} has no field {sorted(fields)[0]!r}")
    return cls(**values)


def _zero(store: Any, desc: Any) -> Any:
    import numpy as np

    _need_rosbags()
    from rosbags.typesys.store import Nodetype  # type: ignore[attr-defined]

    node_type, detail = desc
    if node_type == Nodetype.BASE:
        base = detail[0]
        if base == "string":
            return ""
        if base == "bool":
            return False
        if base in ("float32", "float64"):
            return 0.0
        return 0
    if node_type == Nodetype.NAME:
        return message(detail)
    if node_type == Nodetype.ARRAY:
        inner, length = detail
        if inner[0] == Nodetype.BASE and inner[1][0] not in ("string",):
            return np.zeros(length, dtype=_dtype(inner[1][0]))
        return [_zero(store, inner) for _ in range(length)]
    inner = detail[0]
    if inner[0] == Nodetype.BASE and inner[1][0] not in ("string",):
        return np.zeros(0, dtype=_dtype(inner[1][0]))
    return []


def _dtype(base: str) -> str:
    return {
        "bool": "bool",
        "byte": "uint8",
        "char": "uint8",
        "int8": "int8",
        "uint8": "uint8",
        "int16": "int16",
        "uint16": "uint16",
        "int32": "int32",
        "uint32": "uint32",
        "int64": "int64",
        "uint64": "uint64",
        "float32": "float32",
        "float64": "float64",
    }[base]


def serialize(msg: Any, name: str) -> bytes:
    """The CDR bytes (little-endian, with the encapsulation header) of ``msg``."""
    ensure_type(name)
    return bytes(typestore().serialize_cdr(msg, name))


def deserialize(data: bytes, name: str) -> Any:
    """The message of type ``name`` that the CDR ``data`` hold."""
    ensure_type(name)
    return typestore().deserialize_cdr(bytes(data), name)


def new_gid() -> bytes:
    """A fresh random publisher GID."""
    return os.urandom(GID_SIZE)


@dataclass(frozen=True)
class Attachment:
    """The attachment of an rmw_zenoh sample."""

    sequence: int
    timestamp_ns: int
    gid: bytes

    def encode(self) -> bytes:
        if len(self.gid) != GID_SIZE:
            raise ValueError(f"a GID has {GID_SIZE} bytes, not {len(self.gid)}")
        return _ATTACHMENT.pack(self.sequence, self.timestamp_ns, GID_SIZE) + self.gid

    @classmethod
    def decode(cls, data: bytes) -> Attachment:
        """The attachment in ``data``; ValueError when it is not one."""
        if len(data) < _ATTACHMENT.size:
            raise ValueError(f"an attachment has {_ATTACHMENT.size + GID_SIZE} bytes, not {len(data)}")
        sequence, stamp, size = _ATTACHMENT.unpack_from(data)
        gid = bytes(data[_ATTACHMENT.size : _ATTACHMENT.size + size])
        if size != GID_SIZE or len(gid) != size:
            raise ValueError(f"an attachment's GID has {GID_SIZE} bytes, not {size}")
        return cls(sequence, stamp, gid)
