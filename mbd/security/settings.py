"""The security file: certificates, identities with their passwords, who may control the stack.

One file describes the security of a whole deployment, and every part reads it
(the stack's router and services, observers, the supervisor, ``mbd inject``).
It is a TOML fragment whose parts map onto Zenoh's own configuration
(:mod:`mbd.security.zenoh_config`)::

    # paths are relative to this file
    [tls]                       # transport/link/tls
    root_ca = "ca.pem"          #   root_ca_certificate: the CA every certificate is signed by
    mutual = true               #   enable_mtls: the stack asks every peer for a certificate

    [identity.stack]            # transport/auth/usrpwd (user, password; the router's dictionary)
    password = "..."            #   and, with TLS, the identity's certificate and key
    certificate = "stack.pem"   #   (listen_certificate / connect_certificate)
    key = "stack-key.pem"       #   (listen_private_key / connect_private_key)

    [identity.supervisor]
    password = "..."
    certificate = "supervisor.pem"
    key = "supervisor-key.pem"

    [access]                    # access_control (default_permission "deny")
    control = ["supervisor", "operator"]   # may call the launcher's and the fault queryables

    [access.robots]             # optional: per robot (namespace), who may control it
    r1 = ["supervisor-r1"]      #   instead of ``control`` (docs/fleet.md)

    [zenoh]                     # optional: any other Zenoh setting, by its config path
    "transport/link/tls/verify_name_on_connect" = true

A system that does not authenticate (a third-party Zenoh deployment, a ROS 2
robot on rmw_zenoh) is reached with ``--security none`` (or a file holding only
``security = "none"``): no credentials are presented and nothing is checked
(:func:`no_security`).  Plain ``tcp/`` is then allowed on loopback; across hosts
only when the user says so (``--allow-plain-remote``, ``$MBD_ALLOW_PLAIN_REMOTE``,
or ``allow_plain_remote = true`` beside ``security = "none"``), with a warning
line.  The stack's own default stays secured.

The stack's router trusts every identity the file lists with a password, and each
service's own (``service-<component>``, a password derived from ``stack``'s, or one
the file lists); a host that only runs a supervisor needs only its own identity in
its copy.  Identities named in ``access.control`` may call the control queryables;
``stack`` is the launcher and its hub; a service may use only its own keys (the
application's :class:`~mbd.security.zenoh_config.ServiceKeys`); every other
identity may read the data keys and nothing else.  Without a file (and without ``$MBD_SECURITY``) the stack and the
project's commands share credentials made on first use in
``$XDG_STATE_HOME/mbd/credentials.toml`` (mode 0600), as Jupyter keeps its token.
"""

from __future__ import annotations

import os
import re
import stat
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from mbd.errors import UsageError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "SECURITY_ENV",
    "IDENTITY_ENV",
    "PLAIN_REMOTE_ENV",
    "NONE",
    "no_security",
    "STACK",
    "SUPERVISOR",
    "OPERATOR",
    "OBSERVER",
    "CONTROL_ROLES",
    "PASSWORD_ENV",
    "SERVICE_PREFIX",
    "service_identity_name",
    "derive_password",
    "TlsFiles",
    "Identity",
    "Security",
    "load_security",
    "credentials_path",
    "default_credentials",
    "resolve_security",
    "use_security_file",
    "add_security_options",
    "write_security",
]

#: Environment variable naming the security file every process of a deployment reads.
SECURITY_ENV = "MBD_SECURITY"
#: Environment variable naming the identity a process presents (overrides its role's).
IDENTITY_ENV = "MBD_IDENTITY"

#: Environment variable holding the password of the identity ``$MBD_IDENTITY`` names when the
#: security file does not list it: the launcher gives each service its own identity this way
#: (:meth:`Security.service_identities`), so that a service never presents ``stack``.
PASSWORD_ENV = "MBD_IDENTITY_PASSWORD"
#: A service's own identity is ``service-<component>`` (``service-CAN``, ``service-sim``).
SERVICE_PREFIX = "service-"

#: Environment variable that allows ``--security none`` on plain ``tcp/`` across hosts.
PLAIN_REMOTE_ENV = "MBD_ALLOW_PLAIN_REMOTE"
#: The security setting of systems that do not authenticate: ``--security none``.
NONE = "none"

STACK = "stack"
SUPERVISOR = "supervisor"
OPERATOR = "operator"
OBSERVER = "observer"
#: The identities that may control the stack unless the file says otherwise.
CONTROL_ROLES = (SUPERVISOR, OPERATOR)

_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_SECTIONS = {"tls", "identity", "access", "zenoh"}
_NONE_KEYS = {"security", "allow_plain_remote"}


def service_identity_name(component: str) -> str:
    """The identity of the service ``component`` on the stack's hub: ``service-<component>``."""
    return f"{SERVICE_PREFIX}{component}"


def derive_password(secret: str, name: str) -> str:
    """The password of identity ``name`` derived from ``secret`` (the stack identity's password).

    HMAC-SHA256 (RFC 2104) of the name, keyed by the secret, in URL-safe base64 (32
    characters): whoever holds the stack's password (its launcher and hub) makes every
    service's, a service holds only its own, and a credentials file with one ``stack``
    identity, from before services had identities, gives them all.
    """
    import base64
    import hashlib
    import hmac

    digest = hmac.new(secret.encode("utf-8"), b"mbd service identity\0" + name.encode("utf-8"), hashlib.sha256).digest()
    return base64.urlsafe_b64encode(digest[:24]).decode("ascii")


@dataclass(frozen=True)
class TlsFiles:
    """The CA certificate every link is checked against, and whether the stack asks peers for theirs."""

    root_ca: Path
    mutual: bool = True


@dataclass(frozen=True)
class Identity:
    """Who a session says it is: a user name with its password, and its certificate where TLS is on."""

    name: str
    password: str | None = None
    certificate: Path | None = None
    key: Path | None = None


@dataclass(frozen=True)
class Security:
    """A deployment's security: from a file, or the credentials made on first start."""

    source: Path
    identities: Mapping[str, Identity]
    tls: TlsFiles | None = None
    control: tuple[str, ...] = CONTROL_ROLES
    zenoh: Mapping[str, Any] = field(default_factory=dict)
    generated: bool = False
    robots: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def controllers(self, namespace: str | None) -> tuple[str, ...]:
        """Who may control the stack of ``namespace`` (``"*"``: a base station's router, every robot).

        A robot named in ``[access.robots]`` is controlled by the identities listed
        there; any other robot, and a base station, by ``control``.  A robot's own
        supervisor (listed for its robot, not in ``control``) thus controls that robot
        only, whatever router it connects to.
        """
        if namespace is None or namespace == "*":
            return self.control
        return self.robots.get(namespace, self.control)

    #: ``security = "none"``: no credentials presented, none checked.
    none: bool = False
    #: With :attr:`none`: plain ``tcp/`` is allowed across hosts too (with a warning).
    allow_plain_remote: bool = False

    def identity_for(self, role: str) -> Identity | None:
        """The identity a process in ``role`` presents: ``$MBD_IDENTITY``, else the role's own.

        In a robot's namespace (``$MBD_NAMESPACE``) the robot's own ``<role>-<robot>``
        comes first.  ``operator`` falls back to ``supervisor`` (both may control); ``observer``
        falls back to any identity that may not control (least privilege first).
        """
        wanted = os.environ.get(IDENTITY_ENV) or role
        robot = os.environ.get("MBD_NAMESPACE")  # mbd.namespace.NAMESPACE_ENV
        if robot and f"{wanted}-{robot}" in self.identities:  # a robot's own identity (mbd security init --robot)
            return self.identities[f"{wanted}-{robot}"]
        if wanted in self.identities:
            return self.identities[wanted]
        given = os.environ.get(PASSWORD_ENV)
        if given and os.environ.get(IDENTITY_ENV):  # an identity its parent made for it (a service's own)
            stack = self._stack_identity()
            return Identity(wanted, given, stack.certificate if stack else None, stack.key if stack else None)
        if wanted == OPERATOR and SUPERVISOR in self.identities:
            return self.identities[SUPERVISOR]
        if wanted == OBSERVER:
            for name, identity in sorted(self.identities.items()):
                if name not in self.control and name != STACK:
                    return identity
        return None

    def _stack_identity(self) -> Identity | None:
        # always ``stack`` itself, whatever the namespace: the launcher and its hub must agree
        return self.identities.get(STACK)

    def service_identities(self, components: Sequence[str]) -> dict[str, Identity]:
        """Each service's own identity (``service-<component>``): the one the file lists, else
        one whose password is derived from the stack identity's (:func:`derive_password`),
        with the stack's certificate and key.  Empty without a stack password (no security, or
        certificates only): the services then present ``stack`` as the launcher does."""
        stack = self._stack_identity()
        found: dict[str, Identity] = {}
        for component in components:
            name = service_identity_name(component)
            if name in self.identities:
                found[name] = self.identities[name]
            elif stack is not None and stack.password:
                found[name] = Identity(name, derive_password(stack.password, name), stack.certificate, stack.key)
        return found


def _fail(source: Path, message: str) -> UsageError:
    return UsageError(message, source=str(source))


def _path(source: Path, value: Any, what: str) -> Path:
    if not isinstance(value, str) or not value:
        raise _fail(source, f"{what} must be a file name")
    path = Path(value)
    path = path if path.is_absolute() else source.parent / path
    if not path.is_file():
        raise _fail(source, f"{what} {value!r}: no such file")
    return path


def _identities(source: Path, table: Any) -> dict[str, Identity]:
    if not isinstance(table, dict):
        raise _fail(source, "[identity] must hold one table per identity ([identity.NAME])")
    found: dict[str, Identity] = {}
    for name, entry in table.items():
        if not _NAME.match(name):
            raise _fail(source, f"identity name {name!r} may hold only letters, digits and _ . -")
        if not isinstance(entry, dict):
            raise _fail(source, f"[identity.{name}] must be a table")
        unknown = set(entry) - {"password", "certificate", "key"}
        if unknown:
            raise _fail(source, f"[identity.{name}] has unknown keys: {', '.join(sorted(unknown))}")
        password = entry.get("password")
        if password is not None and (
            not isinstance(password, str) or not password or ":" in password or "\n" in password
        ):
            raise _fail(source, f"[identity.{name}] password must be a non-empty string without ':' or newlines")
        certificate = (
            _path(source, entry["certificate"], f"[identity.{name}] certificate") if "certificate" in entry else None
        )
        key = _path(source, entry["key"], f"[identity.{name}] key") if "key" in entry else None
        if (certificate is None) != (key is None):
            raise _fail(source, f"[identity.{name}] needs both certificate and key, or neither")
        found[name] = Identity(name, password, certificate, key)
    return found


def _plain_remote_wanted() -> bool:
    return os.environ.get(PLAIN_REMOTE_ENV, "") not in ("", "0", "false", "no")


def no_security(allow_plain_remote: bool | None = None, source: Path | None = None) -> Security:
    """The security of a system that does not authenticate: no identities, no TLS, no checks.

    ``allow_plain_remote`` (default ``$MBD_ALLOW_PLAIN_REMOTE``) also allows plain
    ``tcp/`` endpoints off loopback (see :func:`mbd.security.endpoints.check_endpoint`).
    """
    remote = _plain_remote_wanted() if allow_plain_remote is None else allow_plain_remote
    return Security(source or Path(NONE), {}, none=True, allow_plain_remote=remote)


def _none_file(source: Path, data: dict[str, Any]) -> Security:
    if data.get("security") != NONE:
        raise _fail(source, f'security = {data.get("security")!r}: the only value is "none" (or leave it out)')
    others = set(data) - _NONE_KEYS
    if others:
        raise _fail(source, f'security = "none" presents no credentials: remove {", ".join(sorted(others))}')
    remote = data.get("allow_plain_remote", False)
    if not isinstance(remote, bool):
        raise _fail(source, "allow_plain_remote must be true or false")
    return no_security(remote or _plain_remote_wanted(), source)


def load_security(path: str | os.PathLike[str], generated: bool = False) -> Security:
    """Read and check a security file; UsageError naming the file (and line) when it is wrong.

    ``none`` (not a file) is :func:`no_security`.
    """
    if str(path) == NONE:
        return no_security()
    source = Path(path)
    try:
        data = tomllib.loads(source.read_text(encoding="utf-8"))
    except OSError as error:
        raise _fail(source, f"cannot read the security file: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        where = re.search(r"\(at line (\d+), column (\d+)\)", str(error))
        line, column = (int(where.group(1)), int(where.group(2))) if where else (None, None)
        raise UsageError(
            f"not a TOML security file: {str(error).split(' (at ')[0]}", str(source), line, column
        ) from None
    if "security" in data or "allow_plain_remote" in data:
        return _none_file(source, data)
    unknown = set(data) - _SECTIONS
    if unknown:
        raise _fail(source, f"unknown sections: {', '.join(sorted(unknown))} (known: {', '.join(sorted(_SECTIONS))})")
    tls = None
    if "tls" in data:
        entry = data["tls"]
        if not isinstance(entry, dict) or "root_ca" not in entry:
            raise _fail(source, "[tls] needs root_ca, the CA certificate")
        mutual = entry.get("mutual", True)
        if not isinstance(mutual, bool):
            raise _fail(source, "[tls] mutual must be true or false")
        tls = TlsFiles(_path(source, entry["root_ca"], "[tls] root_ca"), mutual)
    identities = _identities(source, data.get("identity", {}))
    if any(i.password for i in identities.values()):
        mode = source.stat().st_mode
        if mode & (stat.S_IRWXG | stat.S_IRWXO):
            raise _fail(source, f"others may read the passwords in it (mode {stat.S_IMODE(mode):o}): chmod 600 it")
    control = data.get("access", {}).get("control", list(CONTROL_ROLES))
    if not isinstance(control, list) or not all(isinstance(c, str) for c in control):
        raise _fail(source, "[access] control must be a list of identity names")
    if STACK in control:
        raise _fail(source, f"[access] control must not name {STACK!r}, the stack's own identity")
    robots = data.get("access", {}).get("robots", {})
    if not isinstance(robots, dict) or not all(
        isinstance(v, list) and all(isinstance(c, str) for c in v) for v in robots.values()
    ):
        raise _fail(source, "[access.robots] must map each robot's namespace to a list of identity names")
    if any(STACK in v for v in robots.values()):
        raise _fail(source, f"[access.robots] must not name {STACK!r}, the stack's own identity")
    zenoh_settings = data.get("zenoh", {})
    if not isinstance(zenoh_settings, dict):
        raise _fail(source, "[zenoh] must be a table of Zenoh config paths and values")
    return Security(
        source,
        identities,
        tls,
        tuple(control),
        dict(zenoh_settings),
        generated,
        {name: tuple(v) for name, v in robots.items()},
    )


def credentials_path() -> Path:
    """``$XDG_STATE_HOME/mbd/credentials.toml`` (``~/.local/state`` when unset)."""
    state = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(state) / "mbd" / "credentials.toml"


def write_security(
    path: Path,
    identities: Mapping[str, Identity],
    tls: TlsFiles | None = None,
    control: tuple[str, ...] = CONTROL_ROLES,
    header: str = "",
    robots: Mapping[str, Sequence[str]] | None = None,
) -> None:
    """Write a security file atomically, mode 0600, with paths relative to its folder."""

    def rel(p: Path) -> str:
        try:
            return str(p.relative_to(path.parent))
        except ValueError:
            return str(p)

    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    if tls is not None:
        lines += ["", "[tls]", f'root_ca = "{rel(tls.root_ca)}"', f"mutual = {str(tls.mutual).lower()}"]
    for name, identity in identities.items():
        lines += ["", f"[identity.{name}]"]
        if identity.password is not None:
            lines.append(f'password = "{identity.password}"')
        if identity.certificate is not None and identity.key is not None:
            lines += [f'certificate = "{rel(identity.certificate)}"', f'key = "{rel(identity.key)}"']
    lines += ["", "[access]", "control = [" + ", ".join(f'"{c}"' for c in control) + "]", ""]
    if robots:
        lines += ["[access.robots]"]
        lines += [f'"{name}" = [' + ", ".join(f'"{c}"' for c in names) + "]" for name, names in robots.items()] + [""]
    _write_private(path, "\n".join(lines))


def _write_private(path: Path, text: str, exclusive: bool = False) -> None:
    """Write ``text`` to ``path`` with mode 0600 through a temporary file; ``exclusive``: never replace."""
    import tempfile  # here: a supervisor that never writes settings does not hold it

    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")  # mode 0600
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        if exclusive:
            os.link(temporary, path)  # FileExistsError when another process made it first
        else:
            os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def default_credentials(path: Path | None = None) -> Security:
    """The credentials made on first start: read them, or make them (0600) when there are none.

    Four identities with random passwords (``secrets.token_urlsafe``): ``stack``,
    ``supervisor``, ``operator`` and ``observer``; each service's own
    (:meth:`Security.service_identities`) is derived from ``stack``'s, so a file from
    before services had identities gives them too.  Two processes making them at
    once agree: the first file linked in place wins and both read it.  A file that
    others than its owner may read is refused.
    """
    where = path or credentials_path()
    if not where.exists():
        import secrets  # hashlib's OpenSSL (4 MB) only where credentials are made

        identities = {
            name: Identity(name, secrets.token_urlsafe(24)) for name in (STACK, SUPERVISOR, OPERATOR, OBSERVER)
        }
        header = (
            "Credentials of the mbd robot stack on this machine, made on first start.\n"
            "Keep this file private (mode 0600); delete it to make new ones.  Each service joins as\n"
            "service-COMPONENT, with a password derived from stack's: it may use only its own keys."
        )
        lines = [f"# {line}" for line in header.splitlines()]
        for name, identity in identities.items():
            lines += ["", f"[identity.{name}]", f'password = "{identity.password}"']
        lines += ["", "[access]", "control = [" + ", ".join(f'"{c}"' for c in CONTROL_ROLES) + "]", ""]
        try:
            _write_private(where, "\n".join(lines), exclusive=True)
        except FileExistsError:
            pass
    mode = where.stat().st_mode
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise UsageError(f"others may read the credentials (mode {stat.S_IMODE(mode):o}): chmod 600 it", str(where))
    return load_security(where, generated=True)


def use_security_file(path: str | os.PathLike[str] | None, allow_plain_remote: bool = False) -> None:
    """Make ``path`` the security of this process and its children (``$MBD_SECURITY``), once checked.

    ``none`` is :func:`no_security`; ``allow_plain_remote`` (``--allow-plain-remote``)
    sets ``$MBD_ALLOW_PLAIN_REMOTE`` for this process and its children.
    """
    if allow_plain_remote:
        os.environ[PLAIN_REMOTE_ENV] = "1"
    if path:
        load_security(path)
        os.environ[SECURITY_ENV] = NONE if str(path) == NONE else str(Path(path).resolve())


def add_security_options(parser: Any) -> None:
    """``--security FILE|none`` and ``--allow-plain-remote`` on an argparse parser (every command
    that opens a Zenoh session)."""
    parser.add_argument(
        "--security",
        metavar="FILE|none",
        default=None,
        help="security file (default $MBD_SECURITY, else the stack's own credentials);"
        " 'none' for a system that does not authenticate (no credentials presented)",
    )
    parser.add_argument(
        "--allow-plain-remote",
        action="store_true",
        help="with --security none: allow plain tcp/ to another host (unauthenticated, unencrypted)",
    )


def resolve_security(explicit: str | os.PathLike[str] | None = None) -> Security:
    """The security in force: the file given, else ``$MBD_SECURITY``, else the default credentials."""
    named = explicit or os.environ.get(SECURITY_ENV)
    if named:
        return load_security(named)
    return default_credentials()
