"""LASER, the laser range finder service: 180 degree scans at 0.5 degree steps.

It reads the scanner's raw link (:data:`~robot.keys.SIM_LASER`) and publishes
``LaserScan`` with ``min_front``, the nearest range within 30 degrees of the
heading (the ``obs_obstacle(l)`` predicate of seed Section 7.3 reads it).
"""

from __future__ import annotations

import sys

import zenoh

from robot.keys import SIM_LASER
from robot.services.base import Service, run_service

__all__ = ["LaserService", "FRONT_HALF_ANGLE", "main"]

FRONT_HALF_ANGLE = 30.0  # degrees


class LaserService(Service):
    component = "LASER"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("raw", key=SIM_LASER)

    def step(self) -> None:
        raw = self.inbox.fresh("raw")
        if raw is None:
            return
        ranges = raw["ranges"]
        step = float(raw.get("step", 0.5))
        angle_min = float(raw.get("angle_min", -90.0))
        front = [r for i, r in enumerate(ranges) if abs(angle_min + i * step) <= FRONT_HALF_ANGLE]
        self.publish(
            "LaserScan",
            {"angle_min": angle_min, "step": step, "ranges": ranges, "min_front": min(front) if front else None},
        )


def main() -> int:
    return run_service(LaserService)


if __name__ == "__main__":
    sys.exit(main())
