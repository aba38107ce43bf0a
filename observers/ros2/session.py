"""Zenoh sessions that join a ROS 2 robot's router.

A ROS 2 deployment on rmw_zenoh has no Zenoh authentication: every ROS context is a
peer with multicast scouting off and gossip scouting on, connected to the router.
:func:`ros2_config` makes such a session for mbd (``security`` ``None``/``"none"``);
a security file instead presents that file's credentials (a router that authenticates).
"""

from __future__ import annotations

import json
import os
import time
from typing import Any, Sequence

import zenoh

from mbd.errors import StackUnavailableError, UsageError

__all__ = ["DOMAIN_ENV", "ros2_config", "open_ros2_session", "domain_in_force", "linked"]

#: The environment variable ROS 2 reads its domain from.
DOMAIN_ENV = "ROS_DOMAIN_ID"


def domain_in_force(explicit: int | None = None) -> int:
    """The domain given, else ``$ROS_DOMAIN_ID``, else 0 (ROS 2's own rule)."""
    if explicit is not None:
        if not 0 <= explicit <= 232:
            raise UsageError(f"--domain {explicit} is not a ROS 2 domain (0 to 232)")
        return explicit
    text = os.environ.get(DOMAIN_ENV, "").strip()
    if not text:
        return 0
    if not text.isdigit() or int(text) > 232:
        raise UsageError(f"{DOMAIN_ENV}={text!r} is not a ROS 2 domain (0 to 232)")
    return int(text)


def ros2_config(connect: Sequence[str], listen: Sequence[str] = (), security: str | None = None) -> zenoh.Config:
    """A peer configuration as rmw_zenoh makes one: multicast off, gossip on."""
    if security is not None and security != "none":
        from observers.session import make_config
        from mbd.security import resolve_security

        config = make_config(listen, connect, security=resolve_security(security))
    else:
        from mbd.security.endpoints import parse_endpoint

        for endpoint in (*connect, *listen):
            parse_endpoint(endpoint)  # one line for a malformed endpoint
        config = zenoh.Config()
        config.insert_json5("mode", '"peer"')
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/gossip/enabled", "true")
    return config


def linked(session: Any) -> bool:
    """The session has a link to a router or a peer."""
    info = session.info
    return bool(list(info.routers_zid()) or list(info.peers_zid()))


def open_ros2_session(connect: Sequence[str], security: str | None = None, wait: float = 1.0) -> Any:
    """A session joined to the router at ``connect``; StackUnavailableError (exit 4) when
    no link comes up within ``wait`` seconds."""
    try:
        session = zenoh.open(ros2_config(connect, security=security))
    except zenoh.ZError as error:
        raise StackUnavailableError(f"cannot open a Zenoh session to {', '.join(connect)}: {error}") from None
    deadline = time.monotonic() + wait
    while not linked(session):
        if time.monotonic() >= deadline:
            session.close()  # type: ignore[no-untyped-call]
            raise StackUnavailableError(
                f"nothing answers on {', '.join(connect)} (no Zenoh router or peer listening there)"
            )
        time.sleep(0.02)
    return session
