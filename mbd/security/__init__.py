"""Security of the Zenoh links: one security file, Zenoh's own TLS, authentication and access control.

Every process of a deployment (the stack's router and services, observers, the
supervisor, ``mbd inject``) reads the same description (:mod:`mbd.security.settings`)
and turns it into Zenoh configuration (:mod:`mbd.security.zenoh_config`): TLS and
mutual TLS links (``transport/link/tls``), user/password authentication
(``transport/auth/usrpwd``) and access-control rules per key expression and message
kind (``access_control``), all enforced by Zenoh itself.  Without a security file
the stack makes its own credentials on first start (:func:`default_credentials`,
as Jupyter does with its token).  :mod:`mbd.security.endpoints` is the endpoint
policy (plain TCP on loopback only); :mod:`mbd.security.pki` makes a CA and
certificates for ``mbd security init``.  ``--security none`` (:func:`no_security`)
is for systems that do not authenticate: no credentials, plain ``tcp/``;
:func:`session_config` builds any session's configuration in one place.
"""

from mbd.security.endpoints import Endpoint, check_endpoint, is_loopback, parse_endpoint
from mbd.security.settings import (
    CONTROL_ROLES,
    IDENTITY_ENV,
    NONE,
    PLAIN_REMOTE_ENV,
    SECURITY_ENV,
    Identity,
    Security,
    TlsFiles,
    add_security_options,
    credentials_path,
    default_credentials,
    load_security,
    no_security,
    resolve_security,
    use_security_file,
)
from mbd.security.zenoh_config import (
    AccessKeys,
    acl_config,
    apply_session_security,
    router_security,
    session_config,
    unauthenticated_config,
)

__all__ = [
    "AccessKeys",
    "CONTROL_ROLES",
    "Endpoint",
    "IDENTITY_ENV",
    "Identity",
    "NONE",
    "PLAIN_REMOTE_ENV",
    "SECURITY_ENV",
    "Security",
    "TlsFiles",
    "acl_config",
    "add_security_options",
    "apply_session_security",
    "check_endpoint",
    "credentials_path",
    "default_credentials",
    "is_loopback",
    "load_security",
    "no_security",
    "parse_endpoint",
    "resolve_security",
    "router_security",
    "session_config",
    "unauthenticated_config",
    "use_security_file",
]
