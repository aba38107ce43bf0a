"""Zenoh session helpers shared by observers, the robot stack and tests.

Never multicast: every session is a peer with multicast scouting and gossip
off, listening and/or connecting on explicit endpoints.  The endpoints and the
credentials follow the security in force (:mod:`mbd.security`: the security
file, else the stack's own credentials): plain ``tcp/`` on loopback only,
``tls/`` or ``quic/`` with authentication anywhere else.  A session presents
the identity of its ``role`` (``observer`` unless told).  The robot stack's
default endpoint is :data:`DEFAULT_ENDPOINT`.  A session speaks in the robot's
namespace in force (``$MBD_NAMESPACE``, :mod:`mbd.namespace`) unless told.

Zenoh callbacks run on Zenoh's own threads and must not block or call Zenoh: an
observer's callback only enqueues (:meth:`mbd.observers.observer.Observer.notify`)
and the owner drains the queue in its own loop.
"""

from __future__ import annotations

import socket
from typing import Sequence

import zenoh

from mbd.security import Security, session_config
from mbd.security.settings import OBSERVER

__all__ = [
    "DEFAULT_ENDPOINT",
    "make_config",
    "open_session",
    "free_endpoint",
    "free_port",
    "TRACE_CHUNK",
    "trace_key",
]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def make_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    security: Security | None = None,
    role: str = OBSERVER,
    namespace: str | None = None,
) -> zenoh.Config:
    """A peer configuration on the given endpoints, multicast scouting off, secured.

    ``namespace``: the robot's namespace of the session (None: ``$MBD_NAMESPACE``;
    ``""``: none, for a router or a fleet-wide session).

    ``security`` defaults to :func:`mbd.security.resolve_security`; an endpoint the
    policy refuses raises :class:`mbd.errors.UsageError` (one line saying what is
    missing).
    """
    return session_config(listen, connect, security=security, role=role, namespace=namespace)


def open_session(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    security: Security | None = None,
    role: str = OBSERVER,
    namespace: str | None = None,
) -> zenoh.Session:
    """Open a Zenoh peer session (see :func:`make_config`)."""
    return zenoh.open(make_config(listen, connect, security=security, role=role, namespace=namespace))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def free_endpoint() -> str:
    """A ``tcp/127.0.0.1:PORT`` endpoint on a port that is free right now."""
    return f"tcp/127.0.0.1:{free_port()}"


#: The last chunk of a call's trace key (a Zenoh verbatim chunk: ``robot/**`` does
#: not match it, so traces reach only the observers that ask for them).
TRACE_CHUNK = "@trace"


def trace_key(key: str) -> str:
    """The key on which a service announces each call of the queryable ``key``."""
    return f"{key.rstrip('/')}/{TRACE_CHUNK}"
