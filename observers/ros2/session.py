"""Zenoh sessions that join a ROS 2 robot's router.

A ROS 2 deployment on rmw_zenoh has no Zenoh authentication: every ROS context is a
peer with multicast scouting off and gossip on, connected to the router.  mbd joins as a
Zenoh *client* of that router (as the supervisor joins its own stack): everything it
sends and receives goes through the router, so its tokens and queries reach every node
whatever links the peers have among themselves.  The ROS 2 commands default to
``--security none`` (:func:`mbd.security.no_security`); a security file instead
presents that file's credentials, for a router that authenticates.
"""

from __future__ import annotations

import os
from typing import Any, Sequence

import zenoh

from mbd.errors import StackUnavailableError, UsageError
from mbd.security import resolve_security
from mbd.security.reach import check_linked
from mbd.security.zenoh_config import session_config

__all__ = ["DOMAIN_ENV", "MAX_DOMAIN", "open_ros2_session", "domain_in_force"]

#: The environment variable ROS 2 reads its domain from.
DOMAIN_ENV = "ROS_DOMAIN_ID"
#: The largest domain id ROS 2 accepts.
MAX_DOMAIN = 232


def domain_in_force(explicit: int | None = None) -> int:
    """The domain given, else ``$ROS_DOMAIN_ID``, else 0 (ROS 2's own rule)."""
    if explicit is not None:
        if not 0 <= explicit <= MAX_DOMAIN:
            raise UsageError(f"--domain {explicit} is not a ROS 2 domain (0 to {MAX_DOMAIN})")
        return explicit
    text = os.environ.get(DOMAIN_ENV, "").strip()
    if not text:
        return 0
    if not text.isdigit() or int(text) > MAX_DOMAIN:
        raise UsageError(f"{DOMAIN_ENV}={text!r} is not a ROS 2 domain (0 to {MAX_DOMAIN})")
    return int(text)


def open_ros2_session(connect: Sequence[str], security: str | None = "none") -> Any:
    """A client session of the router at ``connect``; :class:`StackUnavailableError`
    (exit 4, one line with the likely cause) when it cannot link."""
    from mbd.security.endpoints import parse_endpoint

    for endpoint in connect:
        try:
            parse_endpoint(endpoint)
        except UsageError as bad:
            raise UsageError(f"--connect: {bad}") from None
    chosen = resolve_security(security)
    config = session_config(connect=connect, security=chosen, mode="client")
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        from mbd.security.reach import why_unlinked

        raise StackUnavailableError("; ".join(why_unlinked(e, chosen) for e in connect)) from None
    try:
        check_linked(session, connect, chosen)
    except BaseException:
        session.close()
        raise
    return session
