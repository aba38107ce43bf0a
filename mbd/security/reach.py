"""Why a session reaches nothing: nothing listening, or the peer refused its credentials.

A Zenoh session that cannot link to its endpoint does not fail by itself (a peer
keeps retrying), and a peer that refuses the credentials it was shown looks the
same from inside the session: no peer, no router.  :func:`wait_linked` waits for
a link; :func:`why_unlinked` tells the two causes apart with one plain TCP
connect to the endpoint's address (refused or timed out: nothing listens there;
accepted: something listens and refused the Zenoh session, which for Zenoh means
the authentication or TLS handshake failed).  :func:`check_linked` turns that
into a :class:`~mbd.errors.StackUnavailableError` (exit status 4) of one line
naming the endpoint and the likely cause.
"""

from __future__ import annotations

import socket
import time
from typing import TYPE_CHECKING, Any, Sequence

from mbd.errors import StackUnavailableError
from mbd.security.endpoints import parse_endpoint

if TYPE_CHECKING:  # pragma: no cover
    from mbd.security.settings import Security

__all__ = ["LINK_WAIT", "linked", "wait_linked", "listening", "why_unlinked", "check_linked"]

#: Seconds a session is given to link to its endpoint before the command says why it did not.
LINK_WAIT = 3.0


def linked(session: Any) -> bool:
    """The session has at least one peer or router."""
    info = session.info
    return bool(list(info.routers_zid())) or bool(list(info.peers_zid()))


def wait_linked(session: Any, timeout: float = LINK_WAIT, poll: float = 0.02) -> bool:
    """Whether ``session`` links to a peer or router within ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        if linked(session):
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll)


def listening(endpoint: str, timeout: float = 1.0) -> bool:
    """Something accepts a TCP connection on the endpoint's address (TLS and QUIC ports included:
    a QUIC endpoint is probed as TCP and so reads as not listening)."""
    parsed = parse_endpoint(endpoint)
    try:
        with socket.create_connection((parsed.host, parsed.port), timeout=timeout):
            return True
    except OSError:
        return False


def why_unlinked(endpoint: str, security: Security | None = None) -> str:
    """One line: ``ENDPOINT: CAUSE`` for a session that could not link to ``endpoint``."""
    if not listening(endpoint):
        return f"{endpoint}: nothing listening (no Zenoh router or peer accepts connections there)"
    if security is not None and security.none:
        return (
            f"{endpoint}: authentication refused (something listens there and refused a session without"
            " credentials: give its security file instead of --security none)"
        )
    return (
        f"{endpoint}: authentication refused (something listens there and refused our credentials;"
        " a system that does not authenticate needs --security none)"
    )


def check_linked(
    session: Any, endpoints: Sequence[str], security: Security | None = None, timeout: float = LINK_WAIT
) -> None:
    """Return once ``session`` is linked; StackUnavailableError naming the first endpoint's cause otherwise."""
    if not endpoints or wait_linked(session, timeout):
        return
    raise StackUnavailableError("; ".join(why_unlinked(e, security) for e in endpoints))
