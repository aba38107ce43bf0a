"""WM, the world model: the robot's pose from odometry, fused with objects and goals.

``in(WM, WorldState) = {MotionDelta}``: the pose is dead reckoned from every
``MotionDelta``, so the world state is published only while odometry comes in;
the ball (from ``ObjectMeasurement``) and the goal (from ``GoalMeasurement``)
are added when fresh (a weak dependency, seed Section 6.2: ``(WM, OT)``).
"""

from __future__ import annotations

import math
import sys
from typing import Any

import zenoh

from mbd.robot.services.base import Service, run_service

__all__ = ["WorldModel", "main"]

START_POSE = (-2.0, 0.0, 0.0)


class WorldModel(Service):
    component = "WM"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("MotionDelta", every=True)
        self.subscribe("ObjectMeasurement")
        self.subscribe("GoalMeasurement")
        self.x, self.y, self.theta = START_POSE

    def _integrate(self, delta: Any) -> None:
        dx, dy, dtheta = (float(v) for v in delta["delta"])
        c, s = math.cos(self.theta), math.sin(self.theta)
        x, y = self.x + c * dx - s * dy, self.y + s * dx + c * dy
        if not all(math.isfinite(v) for v in (x, y, dtheta)):
            raise ValueError("not a finite motion")
        self.x, self.y = x, y
        self.theta = (self.theta + dtheta + math.pi) % (2 * math.pi) - math.pi

    def step(self) -> None:
        self.each("MotionDelta", self._integrate)
        if self.inbox.fresh("MotionDelta") is None:
            return
        state: dict[str, Any] = {"pose": [round(self.x, 3), round(self.y, 3), round(self.theta, 4)]}
        objects = self.inbox.fresh("ObjectMeasurement")
        ball = objects.get("ball") if objects else None
        if ball:
            angle = self.theta + ball["bearing"]
            state["ball"] = [
                round(self.x + ball["range"] * math.cos(angle), 3),
                round(self.y + ball["range"] * math.sin(angle), 3),
            ]
        else:
            state["ball"] = None
        goals = self.inbox.fresh("GoalMeasurement")
        state["goal_visible"] = bool(goals and goals.get("goal"))
        self.publish("WorldState", state)


def main() -> int:
    return run_service(WorldModel)


if __name__ == "__main__":
    sys.exit(main())
