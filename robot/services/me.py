"""ME, the camera movement estimator: does the image show the robot moving? (seed Section 7.2)

"Based on the provided images a movement estimator measures a movement of the
robot by calculating a significant optical flow in the image."  It filters the
camera's flow and publishes ``VisualMotion`` with ``speed``, the translation
speed plus the rotation rate times 0.3 m, which the ``obs_move(v)`` predicate
reads.
"""

from __future__ import annotations

import math
import sys

import zenoh

from mbd.robot.keys import SIM_CAMERA
from mbd.robot.services.base import Service, run_service

__all__ = ["MovementEstimator", "main"]

SMOOTHING = 0.5
ROTATION_LEVER = 0.3  # metres: how much rotation moves the image compared with translation


class MovementEstimator(Service):
    component = "ME"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("camera", key=SIM_CAMERA)
        self.flow = [0.0, 0.0, 0.0]

    def step(self) -> None:
        frame = self.inbox.fresh("camera")
        if frame is None:
            return
        seen = frame.get("flow", [0.0, 0.0, 0.0])
        self.flow = [f + SMOOTHING * (s - f) for f, s in zip(self.flow, seen)]
        vx, vy, omega = self.flow
        speed = math.hypot(vx, vy) + ROTATION_LEVER * abs(omega)
        self.publish("VisualMotion", {"v": [round(vx, 4), round(vy, 4), round(omega, 4)], "speed": round(speed, 4)})


def main() -> int:
    return run_service(MovementEstimator)


if __name__ == "__main__":
    sys.exit(main())
