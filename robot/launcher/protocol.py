"""The launcher's Zenoh protocol: queryable keys and the JSON form of a component status.

Queryables under ``robot/launcher/`` (payload and answer JSON):

* ``components``: ``{}`` -> ``{"components": [...]}``
* ``status``: ``{"component": X}`` -> a status; ``{}`` -> ``{"statuses": [...]}``
* ``start``, ``stop`` (``"timeout"`` optional), ``wait_ready`` (``"timeout"``): one component
* ``restart``: ``{"stop": [..], "start": [..]}``: stops in the order given, then starts
  in the order given, each start waited for until ready -> ``{"statuses": [...]}``

Requests and answers travel through :mod:`robot.rpc`: an error is Zenoh's error
reply with ``{"error": "..."}``.  ``components`` and ``status`` are read-only
(:data:`READ_OPERATIONS`) and are served apart from the others.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from mbd.repair.process_control import ComponentStatus

__all__ = ["PREFIX", "OPERATIONS", "READ_OPERATIONS", "status_to_json", "status_from_json"]

PREFIX = "robot/launcher"
OPERATIONS = ("components", "status", "start", "stop", "wait_ready", "restart")
READ_OPERATIONS = ("components", "status")


def status_to_json(status: ComponentStatus) -> dict[str, Any]:
    data = asdict(status)
    data["pids"] = list(status.pids)
    return data


def status_from_json(data: dict[str, Any]) -> ComponentStatus:
    return ComponentStatus(
        component=str(data["component"]),
        state=str(data["state"]),
        pids=tuple(int(p) for p in data.get("pids", ())),
        expected=int(data.get("expected", 1)),
        exit_code=data.get("exit_code"),
        detail=str(data.get("detail", "")),
        started_at=data.get("started_at"),
    )
