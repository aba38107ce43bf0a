"""LASER, the laser range finder service: 180 degree scans at 0.5 degree steps.

It reads the scanner's raw link (:data:`~mbd.robot.keys.SIM_LASER`) and publishes
``LaserScan`` with ``min_front``, the nearest range within 30 degrees of the
heading (the ``obs_obstacle(l)`` predicate of seed Section 7.3 reads it).

It also answers the active test ``LaserSweep`` (``robot/laser/sweep``): a fresh look
ahead, ``{"ok": true, "observations": {"obs_obstacle(l)": bool}}`` (an obstacle within
:data:`OBSTACLE_M` in front), for a supervisor that does not watch the laser all the
time (docs/ambiguity.md, active tests).
"""

from __future__ import annotations

import sys
from typing import Any

import zenoh

from mbd.robot.keys import SIM_LASER
from mbd.robot.services.base import Service, run_service

__all__ = ["LaserService", "FRONT_HALF_ANGLE", "OBSTACLE_M", "main"]

FRONT_HALF_ANGLE = 30.0  # degrees
#: The sweep reports an obstacle nearer than this in front (the value observer's threshold).
OBSTACLE_M = 0.5


class LaserService(Service):
    component = "LASER"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("raw", key=SIM_LASER)
        self.serve("LaserSweep", self._sweep)

    @staticmethod
    def _front(raw: dict[str, Any]) -> float | None:
        ranges = raw["ranges"]
        step = float(raw.get("step", 0.5))
        angle_min = float(raw.get("angle_min", -90.0))
        front = [r for i, r in enumerate(ranges) if abs(angle_min + i * step) <= FRONT_HALF_ANGLE]
        return min(front) if front else None

    def _sweep(self, request: Any) -> dict[str, Any]:
        raw = self.inbox.fresh("raw")
        nearest = self._front(raw) if raw is not None else None
        if nearest is None:
            return {"ok": False, "error": "no fresh scan"}
        return {"ok": True, "observations": {"obs_obstacle(l)": nearest < OBSTACLE_M}, "min_front": nearest}

    def step(self) -> None:
        raw = self.inbox.fresh("raw")
        if raw is None:
            return
        self.publish(
            "LaserScan",
            {
                "angle_min": float(raw.get("angle_min", -90.0)),
                "step": float(raw.get("step", 0.5)),
                "ranges": raw["ranges"],
                "min_front": self._front(raw),
            },
        )


def main() -> int:
    return run_service(LaserService)


if __name__ == "__main__":
    sys.exit(main())
