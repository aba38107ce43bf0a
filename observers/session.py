"""Zenoh session helpers shared by observers, the robot stack and tests.

Never multicast: every session is a peer with multicast scouting and gossip
off, listening and/or connecting on explicit endpoints.  The endpoints and the
credentials follow the security in force (:mod:`mbd.security`: the security
file, else the stack's own credentials): plain ``tcp/`` on loopback only,
``tls/`` or ``quic/`` with authentication anywhere else.  A session presents
the identity of its ``role`` (``observer`` unless told).  The robot stack's
default endpoint is :data:`DEFAULT_ENDPOINT`.

Zenoh callbacks run on Zenoh's own threads and must not block or call Zenoh:
:class:`EventQueue` is the one thing a callback should touch; the owner drains it
in its own loop.
"""

from __future__ import annotations

import json
import queue
import socket
import time
from dataclasses import dataclass
from typing import Any, Sequence

import zenoh

from mbd.security import Security, apply_session_security, resolve_security
from mbd.security.settings import OBSERVER

__all__ = [
    "DEFAULT_ENDPOINT",
    "make_config",
    "open_session",
    "free_endpoint",
    "EventQueue",
    "Event",
    "TRACE_CHUNK",
    "trace_key",
    "announce_call",
]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def make_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    security: Security | None = None,
    role: str = OBSERVER,
) -> zenoh.Config:
    """A peer configuration on the given endpoints, multicast scouting off, secured.

    ``security`` defaults to :func:`mbd.security.resolve_security`; an endpoint the
    policy refuses raises :class:`mbd.errors.UsageError` (one line saying what is
    missing).
    """
    config: zenoh.Config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    apply_session_security(config, security or resolve_security(), role, listen=listen, connect=connect)
    return config


def open_session(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    security: Security | None = None,
    role: str = OBSERVER,
) -> zenoh.Session:
    """Open a Zenoh peer session (see :func:`make_config`)."""
    return zenoh.open(make_config(listen, connect, security=security, role=role))


def free_endpoint() -> str:
    """A ``tcp/127.0.0.1:PORT`` endpoint on a port that is free right now (for tests)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"


@dataclass(frozen=True)
class Event:
    """Something a Zenoh callback saw: ``kind`` (sample, delete, query, ...), key, payload."""

    kind: str
    key: str
    payload: bytes = b""
    extra: Any = None


class EventQueue:
    """A thread-safe queue that Zenoh callbacks put into and the owner drains.

    It holds at most ``capacity`` events; when full, new events are dropped and
    counted in :attr:`dropped` (a callback must never block).
    """

    def __init__(self, capacity: int = 10_000) -> None:
        self._queue: queue.Queue[Event] = queue.Queue(maxsize=capacity)
        self.dropped = 0

    def put(self, event: Event) -> None:
        try:
            self._queue.put_nowait(event)
        except queue.Full:
            self.dropped += 1

    def drain(self) -> list[Event]:
        """Everything queued so far, oldest first, without blocking."""
        events: list[Event] = []
        while True:
            try:
                events.append(self._queue.get_nowait())
            except queue.Empty:
                return events

    def get(self, timeout: float | None = None) -> Event | None:
        """One event, waiting at most ``timeout`` seconds; None when none came."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None


#: The last chunk of a call's trace key (a Zenoh verbatim chunk: ``robot/**`` does
#: not match it, so traces reach only the observers that ask for them).
TRACE_CHUNK = "@trace"


def trace_key(key: str) -> str:
    """The key on which a service announces each call of the queryable ``key``."""
    return f"{key.rstrip('/')}/{TRACE_CHUNK}"


def announce_call(session: zenoh.Session, key: str, caller: str = "") -> None:
    """Announce one handled call of the queryable ``key`` (for ``calls`` observers).

    Call it from the service's own loop right after answering the query (never
    from inside a Zenoh callback); the payload is
    ``{"caller": ..., "at": <wall clock seconds>}``.
    """
    session.put(trace_key(key), json.dumps({"caller": caller, "at": time.time()}))
