"""Which stack a process, a repair or a budget belongs to: the stack's identity.

A launcher (``mbd robot``, or ``mbd supervise --launch`` for its own children)
makes a stack identity when it starts: a random stack id, the namespace (empty
when the stack has none), its own pid and host, and when it started.  It puts
the id in the environment of every process it starts (:data:`STACK_ID_ENV`), so
the processes of one stack are told from another stack's on the same host
whatever their command lines, and publishes the identity for supervisors
(``<launcher prefix>/identity``, docs/robot.md).  The repair history records the
identity's :meth:`StackIdentity.key` with every attempt, so repair budgets belong
to one stack's life (docs/repair.md).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from typing import Any, Mapping

from mbd.errors import RepairError


def _hostname() -> str:
    """This host's name, as ``socket.gethostname()`` gives it (without the socket module: 0.4 MB)."""
    return os.uname().nodename


__all__ = [
    "STACK_ID_ENV",
    "STACK_NAMESPACE_ENV",
    "IDENTITY_OPERATION",
    "StackIdentity",
    "new_identity",
    "query_identity",
]

#: The environment variable naming the stack id in every process a launcher starts.
STACK_ID_ENV = "MBD_STACK_ID"
#: The environment variable naming the stack's namespace (absent or empty: none).
STACK_NAMESPACE_ENV = "MBD_STACK_NAMESPACE"
#: The launcher's queryable ``<prefix>/identity`` answers the identity.
IDENTITY_OPERATION = "identity"
_MAX_TEXT = 200


@dataclass(frozen=True)
class StackIdentity:
    """One life of one stack: started by the launcher ``pid`` on ``host`` at ``started_at``."""

    stack_id: str
    namespace: str = ""
    pid: int = 0
    host: str = ""
    started_at: float = 0.0

    def key(self) -> str:
        """What the repair history records: ``namespace/stack_id``, or the id without a namespace."""
        return f"{self.namespace}/{self.stack_id}" if self.namespace else self.stack_id

    def on_this_host(self) -> bool:
        """The launcher runs on this machine (its processes are in this process table)."""
        return self.host == _hostname()

    def environment(self) -> dict[str, str]:
        """What the launcher adds to the environment of every process it starts."""
        env = {STACK_ID_ENV: self.stack_id}
        if self.namespace:
            env[STACK_NAMESPACE_ENV] = self.namespace
        return env

    def to_json(self) -> dict[str, Any]:
        return {
            "stack": self.stack_id,
            "namespace": self.namespace,
            "pid": self.pid,
            "host": self.host,
            "started_at": self.started_at,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> StackIdentity:
        """The identity of its JSON object; :class:`RepairError` when it is not one."""
        if not isinstance(data, Mapping):
            raise RepairError("a stack identity is a JSON object")
        stack = data.get("stack")
        if not isinstance(stack, str) or not stack or len(stack) > _MAX_TEXT:
            raise RepairError("a stack identity needs a 'stack' id (text)")
        namespace = data.get("namespace", "") or ""
        host = data.get("host", "") or ""
        pid = data.get("pid", 0)
        started = data.get("started_at", 0.0)
        if (
            not isinstance(namespace, str)
            or not isinstance(host, str)
            or len(namespace) > _MAX_TEXT
            or len(host) > _MAX_TEXT
        ):
            raise RepairError("a stack identity's namespace and host are text")
        if isinstance(pid, bool) or not isinstance(pid, int) or pid < 0:
            raise RepairError("a stack identity's pid is a whole number")
        if isinstance(started, bool) or not isinstance(started, (int, float)):
            raise RepairError("a stack identity's started_at is a number")
        return cls(stack, namespace, pid, host, float(started))


def new_identity(namespace: str = "", pid: int | None = None) -> StackIdentity:
    """A fresh identity for a stack this process starts now (64 random bits of id)."""
    # os.urandom is what secrets.token_hex reads; the secrets module would load hashlib's
    # OpenSSL (4 MB) into every supervisor that only reads an identity
    return StackIdentity(os.urandom(8).hex(), namespace, os.getpid() if pid is None else pid, _hostname(), time.time())


def query_identity(session: Any, prefix: str = "robot/launcher", timeout: float = 5.0) -> StackIdentity | None:
    """The identity the launcher under ``prefix`` answers; None when none answers (an older
    launcher, or processes started without one) or the answer is not an identity."""
    try:
        for reply in session.get(f"{prefix}/{IDENTITY_OPERATION}", timeout=timeout):
            if reply.ok is None:
                continue
            try:
                return StackIdentity.from_json(json.loads(reply.ok.payload.to_bytes()))
            except (ValueError, RecursionError, RepairError):
                return None
    except Exception:  # a closed session, no route: no identity
        return None
    return None
