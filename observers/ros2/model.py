"""What a model says about ROS 2: the node a component is, the topic a connection is.

The model's vocabulary (``docs/contracts.md``): a component may name the ROS 2 node it
is, ``<component name="laser" ros-node="/laser"/>``; a connection may name a topic or
service and its type, ``<connection name="scan" ros-topic="/scan"
ros-type="sensor_msgs/msg/LaserScan"/>`` (``ros-service`` for a service).  mbd keeps
these as plain attributes; this module derives the Zenoh keys from them for the domain
in force: an observer's ``domain``, else ``$ROS_DOMAIN_ID``, else 0.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mbd.observers.ros2.names import (
    LIVELINESS_PREFIX,
    check_ros_name,
    check_ros_type,
    data_key,
    dds_type,
    mangle,
)

if TYPE_CHECKING:
    from mbd.observers.observer import Observer

__all__ = ["RosTopic", "ros_domain", "ros_topic", "ros_node", "node_token_selector", "entity_token_selector"]


class RosTopic:
    """A topic or service of the robot: name, type, hash and Zenoh key in one domain."""

    def __init__(self, domain: int, name: str, type_name: str) -> None:
        from mbd.observers.ros2.wire import type_hash

        self.domain = domain
        self.name = check_ros_name(name, "topic or service")
        self.type = check_ros_type(type_name)
        self.type_hash = type_hash(type_name)
        self.key = data_key(domain, name, type_name, self.type_hash)


def ros_domain(observer: Observer) -> int:
    """The observer's ``domain``, else the domain in force."""
    from mbd.observers.ros2.session import MAX_DOMAIN, domain_in_force

    if observer.optional("domain") is not None:
        domain = observer.integer("domain", minimum=0)
        if domain > MAX_DOMAIN:
            raise observer.error(f"domain={domain} is not a ROS 2 domain (0 to {MAX_DOMAIN})")
        return domain
    try:
        return domain_in_force()
    except Exception as bad:
        raise observer.error(str(bad)) from None


def ros_topic(observer: Observer, connection: str | None, service: bool = False) -> RosTopic:
    """The topic (or service) an observer watches: its own ``topic``/``service`` and ``type``,
    else those its connection declares (``ros-topic``/``ros-service``, ``ros-type``)."""
    word = "service" if service else "topic"
    name = observer.optional(word)
    type_name = observer.optional("type")
    if connection is not None and observer.model is not None:
        declared = observer.model.connections.get(connection)
        if declared is not None:
            name = name or declared.attributes.get(f"ros-{word}")
            type_name = type_name or declared.attributes.get("ros-type")
    if not name or not type_name:
        raise observer.error(
            f'no ROS 2 {word}: give {word}="/name" and type="pkg/{"srv" if service else "msg"}/Type",'
            f" or declare ros-{word} and ros-type on connection {connection!r}"
        )
    try:
        return RosTopic(ros_domain(observer), name, type_name)
    except ValueError as bad:
        raise observer.error(str(bad)) from None


def ros_node(observer: Observer, component: str | None) -> str:
    """The node an observer watches: its ``node``, else its component's ``ros-node``."""
    name = observer.optional("node")
    if name is None and component is not None and observer.model is not None:
        declared = observer.model.components.get(component)
        if declared is not None:
            name = declared.attributes.get("ros-node")
    if not name:
        raise observer.error(f'no ROS 2 node: give node="/ns/name" or ros-node on component {component!r}')
    try:
        return check_ros_name(name, "node")
    except ValueError as bad:
        raise observer.error(str(bad)) from None


def _namespace_and_node(name: str) -> tuple[str, str]:
    namespace, _, node = name.rpartition("/")
    return ("%" if not namespace else mangle(namespace)), node


def node_token_selector(domain: int, node: str) -> str:
    """The key expression of the ``NN`` token of ``node`` (any session, enclave, id)."""
    namespace, short = _namespace_and_node(node)
    return f"{LIVELINESS_PREFIX}/{domain}/*/*/*/NN/*/{namespace}/{short}"


def entity_token_selector(domain: int, kind: str, topic: str, type_name: str) -> str:
    """The key expression of every ``kind`` token (``MP``, ``SS``, ...) on ``topic`` of ``type_name``."""
    return f"{LIVELINESS_PREFIX}/{domain}/*/*/*/{kind}/*/*/*/{mangle(topic)}/{dds_type(type_name)}/*/*"
