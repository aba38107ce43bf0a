"""The endpoint policy: plain TCP on loopback only; elsewhere TLS (or QUIC) with authentication.

A Zenoh endpoint is ``PROTOCOL/HOST:PORT`` (Zenoh's locator syntax, with an
optional ``#`` configuration suffix).  On a loopback address (``127.0.0.0/8``,
``::1``, ``localhost``) any of ``tcp/``, ``tls/`` and ``quic/`` is allowed: only
this machine reaches it, and user/password authentication still guards it.  On
any other address, where the network reaches it, only ``tls/`` or ``quic/`` is
allowed, and only when the security in force holds TLS certificates and a
password for the identity in use; anything else is refused with one line that
says what is missing.

Under ``--security none`` (:func:`mbd.security.settings.no_security`) only plain
``tcp/`` is spoken: on loopback always, across hosts only when the user allowed
it explicitly (``--allow-plain-remote``), and then with one warning line on
stderr per endpoint.
"""

from __future__ import annotations

import ipaddress
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mbd.errors import UsageError

if TYPE_CHECKING:  # pragma: no cover
    from mbd.security.settings import Security

__all__ = ["Endpoint", "parse_endpoint", "is_loopback", "check_endpoint", "PROTOCOLS", "ENCRYPTED", "PLAIN_WARNING"]

#: The link protocols the project speaks.
PROTOCOLS = ("tcp", "tls", "quic")
#: The protocols that encrypt and authenticate the link.
ENCRYPTED = ("tls", "quic")


@dataclass(frozen=True)
class Endpoint:
    """A parsed Zenoh endpoint."""

    protocol: str
    host: str
    port: int

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.protocol}/{host}:{self.port}"


def parse_endpoint(text: str) -> Endpoint:
    """``tcp/127.0.0.1:7447`` -> Endpoint; UsageError naming the endpoint when malformed."""
    protocol, slash, rest = text.partition("/")
    rest = rest.split("#", 1)[0].split("?", 1)[0]
    host, colon, port = rest.rpartition(":")
    host = host.strip("[]")
    if not slash or protocol not in PROTOCOLS:
        raise UsageError(f"endpoint {text!r} is not one of {', '.join(p + '/HOST:PORT' for p in PROTOCOLS)}")
    if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise UsageError(f"endpoint {text!r} has no HOST:PORT")
    return Endpoint(protocol, host, int(port))


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


#: The warning printed once per endpoint reached without security across hosts.
PLAIN_WARNING = (
    "mbd: warning: {endpoint} is reached with --security none across hosts:"
    " no authentication, no encryption; anyone on the network can read and send"
)

_WARNED: set[str] = set()


def _check_without_security(text: str, endpoint: Endpoint, security: Security) -> Endpoint:
    if endpoint.protocol != "tcp":
        raise UsageError(f"endpoint {text}: --security none speaks plain tcp/ only (TLS needs a security file)")
    if is_loopback(endpoint.host):
        return endpoint
    if not security.allow_plain_remote:
        raise UsageError(
            f"endpoint {text} is not on loopback: --security none across hosts needs --allow-plain-remote"
            " (unauthenticated and unencrypted)"
        )
    if str(endpoint) not in _WARNED:
        _WARNED.add(str(endpoint))
        print(PLAIN_WARNING.format(endpoint=endpoint), file=sys.stderr, flush=True)
    return endpoint


def check_endpoint(text: str, security: Security | None, identity: str, listening: bool = False) -> Endpoint:
    """The endpoint, if the policy allows it for ``identity`` under ``security``; UsageError if not.

    ``listening`` is true for the stack's own endpoint, which needs the identity's
    certificate and key; a connecting session needs the CA that signed the stack's.
    """
    endpoint = parse_endpoint(text)
    if security is not None and security.none:
        return _check_without_security(text, endpoint, security)
    if is_loopback(endpoint.host):
        if endpoint.protocol in ENCRYPTED and (security is None or security.tls is None):
            raise UsageError(
                f"endpoint {text} needs TLS certificates: give a security file with [tls] (mbd security init DIR)"
            )
        return endpoint
    if endpoint.protocol not in ENCRYPTED:
        raise UsageError(
            f"endpoint {text} is not on loopback and plain {endpoint.protocol}/ is refused there: "
            "use tls/ with a security file (mbd security init DIR)"
        )
    missing: list[str] = []
    if security is None or security.tls is None:
        missing.append("TLS certificates ([tls] in a security file; mbd security init DIR)")
    else:
        own = security.identities.get(identity)
        if (listening or security.tls.mutual) and (own is None or own.certificate is None or own.key is None):
            missing.append(f"a certificate and key for identity {identity!r}")
    if security is None or identity not in security.identities or not security.identities[identity].password:
        missing.append(f"a password for identity {identity!r}")
    if missing:
        raise UsageError(f"endpoint {text} is not on loopback and needs {' and '.join(missing)}")
    return endpoint
