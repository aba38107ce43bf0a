"""Zenoh sessions of the robot stack, built on :mod:`observers.session`.

The launcher holds the hub: a Zenoh *router* listening on the stack's endpoint
(default ``tcp/127.0.0.1:7447``).  Every service opens a *client* session that
connects to it.  Peers that only connect to a common hub do not see each other
while gossip scouting is off (as :func:`observers.session.make_config` sets it),
so the services are clients and the hub routes; observers and supervisors may
connect as peers or clients alike.  Multicast scouting stays off everywhere.
"""

from __future__ import annotations

import os

import zenoh

from observers.session import DEFAULT_ENDPOINT, make_config
from robot.keys import ENDPOINT_ENV

__all__ = ["stack_endpoint", "open_client", "open_router"]


def stack_endpoint(explicit: str | None = None) -> str:
    """The endpoint given, else ``$MBD_ROBOT_ENDPOINT``, else the default."""
    return explicit or os.environ.get(ENDPOINT_ENV) or DEFAULT_ENDPOINT


def open_client(endpoint: str | None = None) -> zenoh.Session:
    """A client session connected to the stack's hub."""
    config = make_config(connect=[stack_endpoint(endpoint)])
    config.insert_json5("mode", '"client"')
    return zenoh.open(config)


def open_router(endpoint: str | None = None) -> zenoh.Session:
    """The hub: a router session listening on the stack's endpoint."""
    config = make_config(listen=[stack_endpoint(endpoint)])
    config.insert_json5("mode", '"router"')
    return zenoh.open(config)
