"""Zenoh configuration from a :class:`~mbd.security.settings.Security`: TLS, user/password, access control.

Everything maps onto Zenoh's own configuration (see Zenoh's ``DEFAULT_CONFIG.json5``);
nothing here is a protocol of its own:

* ``transport/link/tls``: ``root_ca_certificate``; the identity's certificate and key
  as ``listen_certificate``/``listen_private_key`` and
  ``connect_certificate``/``connect_private_key``; ``enable_mtls`` on both sides when
  the file asks for mutual TLS (a connecting side sends its certificate only then);
* ``transport/auth/usrpwd``: ``user`` and ``password`` of the identity; the hub also
  gets a ``dictionary_file`` of every identity's password, so a session without
  them, or with a wrong one, is refused before it can send anything;
* ``access_control`` on the hub: ``default_permission: deny``, and rules per message
  kind and key expression for four kinds of subject (Zenoh ``usernames``): the
  stack's launcher (``stack``), each service under its own identity (put, serve,
  hold tokens on its own keys, query what it calls: :class:`ServiceKeys`), the
  identities that may control (query the launcher's and the fault queryables), and
  everyone else, who may subscribe to the data keys and query the read-only keys,
  and nothing else.  Zenoh matches a query against a
  rule only when the rule's key expression includes the query's, so a wildcard
  query (``robot/**``) reaches no control queryable, and verbatim chunks (``@fault``)
  are matched by no wildcard at all.

Under ``security = "none"`` nothing of this is added: no credentials, no
dictionary, no TLS, no access control.  :func:`session_config` is the one place
that builds a session's whole configuration (peer or client, multicast scouting
and gossip off, endpoints, security); ``session_config(connect=[e],
security=no_security())`` is the session of a system that does not authenticate.
"""

from __future__ import annotations

import atexit
import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import zenoh

from mbd.errors import UsageError
from mbd.security.endpoints import check_endpoint
from mbd.security.settings import OBSERVER, SERVICE_PREFIX, STACK, Identity, Security, no_security, resolve_security

__all__ = [
    "AccessKeys",
    "ServiceKeys",
    "acl_config",
    "apply_session_security",
    "remove_user_dictionaries",
    "router_security",
    "user_dictionary",
    "session_config",
    "unauthenticated_config",
]

_ALL_MESSAGES = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
]


@dataclass(frozen=True)
class ServiceKeys:
    """What one service of the stack may do under its own identity (``service-<component>``).

    ``publish``: the keys it puts on (its event connections, the ``@trace`` of the calls it
    announces); ``serve``: the queryables it declares and answers (its methods, its fault
    hook); ``tokens``: the liveliness tokens it holds; ``call``: the queryables it queries
    (the methods it calls).  Beyond these it reads what every identity reads.
    """

    publish: tuple[str, ...] = ()
    serve: tuple[str, ...] = ()
    tokens: tuple[str, ...] = ()
    call: tuple[str, ...] = ()


@dataclass(frozen=True)
class AccessKeys:
    """The key expressions the access rules speak of (the application names them).

    ``stack``: everything the stack's own processes use; ``data``: what any
    identity may subscribe to; ``liveliness``: the tokens any identity may watch;
    ``read_queries``: the queryables any identity may query; ``control``: the
    queryables only the control identities may query; ``supervisor``: where the
    control identities may publish and serve (the supervisor's events, findings
    and health); ``services``: each service by component name, what its own identity
    may do (:class:`ServiceKeys`; a component not named presents ``stack``).
    """

    stack: tuple[str, ...]
    data: tuple[str, ...]
    liveliness: tuple[str, ...]
    read_queries: tuple[str, ...]
    control: tuple[str, ...]
    supervisor: tuple[str, ...] = ()
    services: Mapping[str, ServiceKeys] = field(default_factory=dict)


def _under(prefix: str | None, keys: Sequence[str]) -> list[str]:
    return [f"{prefix}/{key}" for key in keys] if prefix else list(keys)


def acl_config(security: Security, access: AccessKeys, namespace: str | None = None) -> dict[str, Any]:
    """Zenoh's ``access_control`` section for the hub (default deny).

    ``namespace``: the hub of a namespaced robot (its keys under ``NAME/``,
    :mod:`mbd.namespace`), or ``"*"`` for a base station's router.  Linked
    routers carry every robot's keys, so the stack identity may use any key; any
    identity may read every robot's data; only the robot's own control identities
    (:meth:`~mbd.security.settings.Security.controllers`) may control it or serve
    its supervisor's keys (on a base station: those that no robot's list names).
    """
    services = {
        name: access.services[name.removeprefix(SERVICE_PREFIX)]
        for name in security.service_identities(sorted(access.services))
    }
    names = sorted(security.identities)
    may_control = security.controllers(namespace)
    controllers = [n for n in names if n in may_control]
    readers = [n for n in names if n not in may_control and n != STACK and n not in services]
    own = namespace
    access, watched = _hub_keys(access, namespace)
    rules = _shared_rules(access, watched)
    serving = ["serve-in", "serve-out"] if access.supervisor else []
    reading = ["read-in", "read-out", "alive-in", "alive-out", "ask-in", "ask-out"]
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for subject, members, allowed in (
        ("stack", [STACK] if STACK in names else [], ["stack"]),
        ("control", controllers, reading + ["control-in", "control-out"] + serving),
        ("read", readers, reading),
    ):
        if members:
            subjects.append({"id": subject, "usernames": members})
            policies.append({"id": subject, "rules": allowed, "subjects": [subject]})
    for name, keys in sorted(services.items()):
        own_rules = _service_rules(name, keys, own, access.data)
        rules += own_rules
        subjects.append({"id": name, "usernames": [name]})
        policies.append({"id": name, "rules": reading + [r["id"] for r in own_rules], "subjects": [name]})
    if namespace and security.tls is not None and STACK in names:
        # a router this one links to (connects to) presents no user name on that link, only
        # its certificate: the routers of the fleet are known by their certificate's name
        subjects.append({"id": "routers", "cert_common_names": [STACK]})
        policies.append({"id": "routers", "rules": ["stack"], "subjects": ["routers"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def _hub_keys(access: AccessKeys, namespace: str | None) -> tuple[AccessKeys, list[str]]:
    """The hub's keys for ``namespace`` (see :func:`acl_config`), and the supervisor's watched keys."""
    every = "*" if namespace else None
    own = namespace
    # a subscriber anywhere in the fleet (``*/robot/supervisor/**``) must be known to the
    # supervisor's publishers, a wider key than the robot's own
    watched = sorted({*_under(every, access.supervisor), *_under(own, access.supervisor)})
    return AccessKeys(
        # ``**`` matches no verbatim chunk (``@trace``, ``@fault``): those keys are named
        stack=("**", *_under("*", [k for k in access.stack if "@" in k])) if namespace else access.stack,
        data=tuple(_under(every, access.data)),
        liveliness=tuple(_under(every, access.liveliness)),
        read_queries=tuple(_under(every, access.read_queries)),
        control=tuple(_under(own, access.control)),
        supervisor=tuple(_under(own, access.supervisor)),
        services=access.services,
    ), watched


def _shared_rules(access: AccessKeys, watched: list[str]) -> list[dict[str, Any]]:
    """The rules every subject's policy picks from: the stack's, reading, asking, control, serving."""
    rules: list[dict[str, Any]] = [
        {
            "id": "stack",
            "messages": _ALL_MESSAGES,
            "flows": ["ingress", "egress"],
            "permission": "allow",
            "key_exprs": list(access.stack),
        },
        {
            "id": "read-in",
            "messages": ["declare_subscriber"],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": list(access.data),
        },
        {
            "id": "read-out",
            "messages": ["put", "delete"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": list(access.data),
        },
        {
            "id": "alive-in",
            "messages": ["declare_liveliness_subscriber", "liveliness_query"],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": list(access.liveliness),
        },
        {
            "id": "alive-out",
            "messages": ["liveliness_token", "reply"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": list(access.liveliness),
        },
        {
            "id": "ask-in",
            "messages": ["query"],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": list(access.read_queries),
        },
        {
            "id": "ask-out",
            "messages": ["reply"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": list(access.read_queries),
        },
        {
            "id": "control-in",
            "messages": ["query"],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": list(access.control),
        },
        {
            "id": "control-out",
            "messages": ["reply"],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": list(access.control),
        },
    ]
    if access.supervisor:
        rules += [
            {
                "id": "serve-in",
                "messages": ["put", "delete", "declare_queryable", "reply", "query", "liveliness_token"],
                "flows": ["ingress"],
                "permission": "allow",
                "key_exprs": list(access.supervisor),
            },
            # the subscribers' declarations reach the publisher: a declared Zenoh publisher
            # sends only where it knows of a matching subscriber
            {
                "id": "serve-out",
                "messages": ["query", "declare_subscriber"],
                "flows": ["egress"],
                "permission": "allow",
                "key_exprs": watched,
            },
        ]
    return rules


def _service_rules(name: str, keys: ServiceKeys, namespace: str | None, watched: Sequence[str]) -> list[dict[str, Any]]:
    """The rules of one service's identity: put on its own keys, declare and answer its own
    queryables, hold its own tokens, query what it calls (and nothing of any other service)."""
    publish, serve, tokens, call = (_under(namespace, k) for k in (keys.publish, keys.serve, keys.tokens, keys.call))
    found: list[dict[str, Any]] = []

    def rule(suffix: str, messages: list[str], flow: str, key_exprs: list[str]) -> None:
        if key_exprs:
            found.append(
                {
                    "id": f"{name}-{suffix}",
                    "messages": messages,
                    "flows": [flow],
                    "permission": "allow",
                    "key_exprs": key_exprs,
                }
            )

    rule("publish", ["put", "delete"], "ingress", publish)
    # a declared publisher sends only where it knows of a subscriber: tell it of every reader's
    # subscriptions (``robot/**`` included, which no one key of its own includes)
    rule("publish-out", ["declare_subscriber"], "egress", [*watched, *publish])
    rule("serve", ["declare_queryable", "reply"], "ingress", serve)
    rule("serve-out", ["query"], "egress", serve)
    rule("token", ["liveliness_token"], "ingress", tokens)
    rule("call", ["query"], "ingress", call)
    rule("call-out", ["reply", "declare_queryable"], "egress", call)
    return found


def _insert(config: zenoh.Config, path: str, value: Any) -> None:
    try:
        config.insert_json5(path, json.dumps(value))
    except Exception as error:  # zenoh raises its own ZError for a bad value
        raise UsageError(f"Zenoh refuses {path} = {json.dumps(value)}: {str(error).split(' at ')[0]}") from None


def _tls(config: zenoh.Config, security: Security, role: str, listening: bool) -> None:
    if security.tls is None:
        return
    tls: dict[str, Any] = {"root_ca_certificate": str(security.tls.root_ca), "enable_mtls": security.tls.mutual}
    identity = security.identity_for(role)
    if identity is not None and identity.certificate is not None and identity.key is not None:
        tls.update({"connect_certificate": str(identity.certificate), "connect_private_key": str(identity.key)})
        if listening:
            tls.update({"listen_certificate": str(identity.certificate), "listen_private_key": str(identity.key)})
    _insert(config, "transport/link/tls", tls)


def apply_session_security(
    config: zenoh.Config,
    security: Security,
    role: str,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    services: Sequence[str] = (),
) -> None:
    """Check the endpoints against the policy and add the identity's credentials and TLS files.

    A session that listens also gets the dictionary of every identity's password
    (with the own identities of the components ``services``), so it accepts only
    sessions that present one of them.
    """
    if security.none:
        for endpoint in [*listen, *connect]:
            check_endpoint(endpoint, security, role, listening=endpoint in listen)
        return
    identity = security.identity_for(role)
    name = identity.name if identity is not None else role
    for endpoint in listen:
        check_endpoint(endpoint, security, name, listening=True)
    for endpoint in connect:
        check_endpoint(endpoint, security, name)
    if identity is not None and identity.password:
        _insert(config, "transport/auth/usrpwd/user", identity.name)
        _insert(config, "transport/auth/usrpwd/password", identity.password)
    if listen:  # whoever listens checks who connects (Zenoh refuses peers it cannot check)
        extra = security.service_identities(services)
        _insert(config, "transport/auth/usrpwd/dictionary_file", str(user_dictionary(security, extra)))
    _tls(config, security, role, listening=bool(listen))
    for path, value in security.zenoh.items():
        _insert(config, path, value)


_DICTIONARIES: dict[tuple[tuple[str, str], ...], Path] = {}


def remove_user_dictionaries() -> None:
    """Remove the password files :func:`user_dictionary` wrote (a hub calls it once Zenoh read them)."""
    for path in _DICTIONARIES.values():
        path.unlink(missing_ok=True)
        try:
            path.parent.rmdir()
        except OSError:
            pass
    _DICTIONARIES.clear()


def _remove_orphan_dictionaries() -> None:
    """Remove this user's password folders whose process is gone (``mbd-users-<pid>-*``)."""
    import shutil
    import tempfile

    for folder in Path(tempfile.gettempdir()).glob("mbd-users-*-*"):
        try:
            pid = int(folder.name.split("-")[2])
            info = folder.lstat()
        except (ValueError, IndexError, OSError):
            continue
        if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or pid == os.getpid() or _alive(pid):
            continue
        shutil.rmtree(folder, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process: alive
        return True
    return True


def user_dictionary(security: Security, extra: Mapping[str, Identity] | None = None) -> Path:
    """Every identity's ``user:password`` in a private file (Zenoh's ``dictionary_file``).

    One file per set of passwords and process, in a private temporary folder
    named after the process, removed when the process exits; the folders of
    processes that died without removing theirs (SIGKILL) are removed by the next
    process that writes one.  ``extra``: identities the file does not list (the
    services' own, :meth:`~mbd.security.settings.Security.service_identities`).
    """
    every = {**(extra or {}), **security.identities}
    entries = tuple(sorted((i.name, i.password) for i in every.values() if i.password))
    _remove_orphan_dictionaries()  # on every call: a process that reuses its own file still sweeps the dead's
    path = _DICTIONARIES.get(entries)
    if path is None or not path.exists():
        if not _DICTIONARIES:
            atexit.register(remove_user_dictionaries)
        import tempfile

        folder = Path(tempfile.mkdtemp(prefix=f"mbd-users-{os.getpid()}-"))  # mode 0700
        path = folder / "users.txt"
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(descriptor, "w", encoding="utf-8") as out:
            out.writelines(f"{name}:{password}\n" for name, password in entries)
        _DICTIONARIES[entries] = path
    return path


def router_security(
    config: zenoh.Config,
    security: Security,
    access: AccessKeys,
    listen: Sequence[str],
    namespace: str | None = None,
    link: Sequence[str] = (),
) -> None:
    """Make ``config`` the secured hub: endpoints checked, TLS, the user dictionary, access control.

    ``link``: other routers this one connects to (checked against the policy as any
    connecting session); ``namespace`` as in :func:`acl_config`.
    """
    apply_session_security(config, security, STACK, listen=listen, connect=link, services=sorted(access.services))
    if not security.none:
        _insert(config, "access_control", acl_config(security, access, namespace))


def session_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    security: Security | None = None,
    role: str = OBSERVER,
    mode: str = "peer",
    namespace: str | None = None,
) -> zenoh.Config:
    """A whole session configuration: ``mode`` (peer, client, router), multicast scouting and
    gossip off (on under ``security = "none"``), the endpoints, and the security in force
    (default :func:`resolve_security`).

    ``namespace``: the robot's namespace of the session (:mod:`mbd.namespace`; None:
    ``$MBD_NAMESPACE``, ``""``: none); a router is never namespaced.

    An endpoint the policy refuses raises :class:`~mbd.errors.UsageError`.
    """
    config: zenoh.Config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    security = security or resolve_security()
    # A system that does not authenticate runs Zenoh's default gossip (rmw_zenoh's peers do):
    # a peer linked only to its router hears the other peers through it, no multicast involved.
    config.insert_json5("scouting/gossip/enabled", "true" if security.none else "false")
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    apply_session_security(config, security, role, listen=listen, connect=connect)
    if mode != "router":
        from mbd.namespace import apply_namespace, current_namespace

        apply_namespace(config, current_namespace() if namespace is None else namespace)
    return config


def unauthenticated_config(
    connect: Sequence[str] = (), listen: Sequence[str] = (), *, mode: str = "peer", allow_plain_remote: bool = False
) -> zenoh.Config:
    """The session of a system that does not authenticate (``--security none``): plain ``tcp/``,
    no credentials; an endpoint off loopback only with ``allow_plain_remote``."""
    return session_config(listen, connect, security=no_security(allow_plain_remote), mode=mode)
