"""Zenoh sessions of the robot stack, built on :mod:`observers.session`.

The launcher holds the hub: a Zenoh *router* listening on the stack's endpoint
(default ``tcp/127.0.0.1:7447``).  Every service opens a *client* session that
connects to it.  Peers that only connect to a common hub do not see each other
while gossip scouting is off (as :func:`observers.session.make_config` sets it),
so the services are clients and the hub routes; observers and supervisors may
connect as peers or clients alike.  Multicast scouting stays off everywhere.
"""

from __future__ import annotations

import json
import os

import zenoh

from mbd.errors import StackUnavailableError, UsageError
from observers.session import DEFAULT_ENDPOINT, make_config
from robot.keys import ENDPOINT_ENV

__all__ = ["stack_endpoint", "open_client", "open_router"]


def stack_endpoint(explicit: str | None = None) -> str:
    """The endpoint given, else ``$MBD_ROBOT_ENDPOINT``, else the default."""
    return explicit or os.environ.get(ENDPOINT_ENV) or DEFAULT_ENDPOINT


def _config(endpoint: str, mode: str, listen: bool) -> zenoh.Config:
    try:
        config = make_config(listen=[endpoint]) if listen else make_config(connect=[endpoint])
    except ValueError as error:
        raise UsageError(f"{error}: the robot stack runs on tcp/127.0.0.1:PORT endpoints") from None
    config.insert_json5("mode", json.dumps(mode))
    return config


def open_client(endpoint: str | None = None) -> zenoh.Session:
    """A client session connected to the stack's hub; StackUnavailableError when nothing listens there."""
    where = stack_endpoint(endpoint)
    try:
        return zenoh.open(_config(where, "client", listen=False))
    except zenoh.ZError:
        raise StackUnavailableError(f"no robot stack answers on {where} (start one with `mbd robot`)") from None


def open_router(endpoint: str | None = None) -> zenoh.Session:
    """The hub: a router session listening on the stack's endpoint; StackUnavailableError when it cannot."""
    where = stack_endpoint(endpoint)
    try:
        return zenoh.open(_config(where, "router", listen=True))
    except zenoh.ZError as error:
        reason = "the address is in use" if "in use" in str(error) else str(error).split(" at ")[0]
        raise StackUnavailableError(f"cannot listen on {where}: {reason}") from None
