"""A fleet of robots on one Zenoh network (docs/fleet.md).

Each robot's stack runs in its own namespace (:mod:`mbd.namespace`: every
key under ``NAME/``), behind its own router; routers of robots and base stations
link to each other (Zenoh's own routing).  :mod:`mbd.fleet.state` is what the fleet
view knows of each robot (pure), :mod:`mbd.fleet.watch` its Zenoh side,
:mod:`mbd.fleet.server` the page and :mod:`mbd.fleet.cli` the ``mbd fleet`` command.
The view reads only the supervisors' keys (:mod:`mbd.supervision.loop`): it imports
nothing of ``robot`` or ``observers``.
"""

from mbd.fleet.state import HEALTHY, UNHEALTHY, UNKNOWN, FleetState, RobotView
from mbd.namespace import NAMESPACE_ENV, apply_namespace, check_namespace, current_namespace, use_namespace

__all__ = [
    "NAMESPACE_ENV",
    "apply_namespace",
    "check_namespace",
    "current_namespace",
    "use_namespace",
    "FleetState",
    "RobotView",
    "HEALTHY",
    "UNHEALTHY",
    "UNKNOWN",
]
