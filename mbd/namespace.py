"""A robot's namespace: every Zenoh key of its stack under ``NAME/``.

Zenoh's own ``namespace`` session setting does the work: a session opened with
namespace ``r1`` puts, subscribes, queries, serves and declares liveliness tokens
on ``r1/<key>`` on the wire while the program keeps speaking of ``<key>`` (the
model's keys stay relative), and what it receives is given back without the
prefix.  Every process of a namespaced stack finds the name in
:data:`NAMESPACE_ENV` (the launcher sets it; ``mbd supervise --namespace`` and
``mbd inject --namespace`` set it for themselves), and every session helper of
the project applies it (:func:`apply_namespace`).  Routers are never namespaced:
they route every robot's keys, and their access rules name the prefixed keys
(:func:`mbd.security.zenoh_config.acl_config`).
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

from mbd.errors import UsageError

__all__ = ["NAMESPACE_ENV", "check_namespace", "current_namespace", "apply_namespace", "use_namespace", "prefixed"]

#: Environment variable naming the namespace of the stack a process belongs to.
NAMESPACE_ENV = "MBD_NAMESPACE"

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,62}$")


def check_namespace(name: str) -> str:
    """``name`` when it is one key chunk of letters, digits and ``_ . -`` (at most 63), else UsageError."""
    if not _NAME.match(name):
        raise UsageError(
            f"--namespace {name!r}: a namespace is one Zenoh key chunk of letters, digits and _ . - "
            "(at most 63, not starting with . or -)"
        )
    return name


def current_namespace() -> str | None:
    """The namespace in force for this process (``$MBD_NAMESPACE``), None when unset or empty."""
    name = os.environ.get(NAMESPACE_ENV) or None
    return check_namespace(name) if name is not None else None


def use_namespace(name: str | None) -> None:
    """Make ``name`` the namespace of this process and its children (checked first); None leaves it."""
    if name:
        os.environ[NAMESPACE_ENV] = check_namespace(name)


def apply_namespace(config: Any, name: str | None) -> None:
    """Set Zenoh's ``namespace`` on a session's configuration (nothing for None)."""
    if name:
        config.insert_json5("namespace", json.dumps(check_namespace(name)))


def prefixed(name: str | None, key: str) -> str:
    """``key`` as it travels on the wire for namespace ``name`` (``name/key``, or ``key``)."""
    return f"{name}/{key}" if name else key
