"""Zenoh sessions of the robot stack, built on :mod:`mbd.observers.session` and :mod:`mbd.security`.

The stack's hub is a Zenoh *router* (:mod:`mbd.robot.launcher.router`) listening on
the stack's endpoint (default ``tcp/127.0.0.1:7447``).  Every service opens a
*client* session that connects to it.  Peers that only connect to a common hub
do not see each other while gossip scouting is off (as
:func:`mbd.observers.session.make_config` sets it), so the services are clients and
the hub routes; observers and supervisors may connect as peers or clients
alike.  Multicast scouting stays off everywhere.

Every session presents an identity of the security in force (``role``:
``stack`` for the stack's own processes, ``supervisor``, ``operator``,
``observer``); the hub enforces who may do what (:data:`mbd.robot.keys.ACCESS`).
"""

from __future__ import annotations

import json
import os
from typing import Sequence

import zenoh

from mbd.errors import StackUnavailableError
from mbd.observers.session import DEFAULT_ENDPOINT, make_config
from mbd.robot.keys import ACCESS, ENDPOINT_ENV
from mbd.security import Security, resolve_security, router_security
from mbd.security.settings import OBSERVER

__all__ = ["stack_endpoint", "open_client", "open_router", "router_config"]


def stack_endpoint(explicit: str | None = None) -> str:
    """The endpoint given, else ``$MBD_ROBOT_ENDPOINT``, else the default."""
    return explicit or os.environ.get(ENDPOINT_ENV) or DEFAULT_ENDPOINT


def open_client(
    endpoint: str | None = None, role: str = OBSERVER, security: Security | None = None, namespace: str | None = None
) -> zenoh.Session:
    """A client session connected to the stack's hub as ``role``; StackUnavailableError when it cannot.

    ``namespace``: the robot's (None: ``$MBD_NAMESPACE``; ``""``: none, fleet-wide).
    """
    where = stack_endpoint(endpoint)
    config = make_config(connect=[where], security=security, role=role, namespace=namespace)
    config.insert_json5("mode", json.dumps("client"))
    try:
        return zenoh.open(config)
    except zenoh.ZError:
        raise StackUnavailableError(
            f"no robot stack answers on {where}, or it refused our credentials (start one with `mbd robot`)"
        ) from None


def router_config(
    listen: list[str], security: Security | None = None, namespace: str | None = None, link: Sequence[str] = ()
) -> zenoh.Config:
    """The hub's configuration: a router on ``listen``, secured with the stack's access rules.

    ``namespace``: the robot whose hub this is (its access rules name its keys under
    ``NAME/``), ``"*"`` for a base station's router; ``link``: other routers to connect
    to (robots and base stations route to each other, Zenoh's own routing).
    """
    security = security or resolve_security()
    config = make_config(listen=listen, connect=list(link), security=security, role="stack", namespace="")
    config.insert_json5("mode", json.dumps("router"))
    if link:  # a linked router that goes away is connected to again, within a second of its return
        config.insert_json5("connect/exit_on_failure", "false")
        config.insert_json5(
            "connect/retry", json.dumps({"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2})
        )
    router_security(config, security, ACCESS, listen, namespace=namespace, link=link)
    return config


def open_router(endpoint: str | None = None, security: Security | None = None) -> zenoh.Session:
    """The hub in this process: a router session listening on the stack's endpoint."""
    where = stack_endpoint(endpoint)
    try:
        return zenoh.open(router_config([where], security))
    except zenoh.ZError as error:
        reason = "the address is in use" if "in use" in str(error) else str(error).split(" at ")[0]
        raise StackUnavailableError(f"cannot listen on {where}: {reason}") from None
