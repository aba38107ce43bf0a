"""Sensors with noise: omnidirectional camera, laser range finder, sonar ring (seed Section 7.2).

The camera reports object measurements (range and bearing of the ball and of
goal posts) and the optical-flow movement estimate of the image (the robot's
motion over ground plus noise); the laser scans 180 degrees in 0.5 degree
steps (361 beams); 24 sonars look out at 15 degree steps.  Noise is Gaussian,
from a seeded :class:`random.Random`.
"""

from __future__ import annotations

import math
import random

from mbd.robot.sim.world import World

__all__ = ["Camera", "Laser", "SonarRing", "LASER_BEAMS", "SONAR_COUNT"]

LASER_BEAMS = 361
LASER_STEP = math.radians(0.5)
LASER_MAX = 8.0
SONAR_COUNT = 24
SONAR_MAX = 4.0
CAMERA_MAX = 7.0


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Camera:
    """The omnidirectional camera: object measurements and the optical-flow estimate."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def frame(self, world: World) -> dict[str, object]:
        pose = world.pose
        ball = None
        goals: list[list[float]] = []
        for obj in world.objects:
            dx, dy = obj.x - pose.x, obj.y - pose.y
            distance = math.hypot(dx, dy)
            if distance > CAMERA_MAX:
                continue
            measured = [
                round(distance * (1.0 + self.rng.gauss(0.0, 0.02)), 3),
                round(_wrap(math.atan2(dy, dx) - pose.theta + self.rng.gauss(0.0, 0.01)), 4),
            ]
            if obj.kind == "ball":
                ball = measured
            elif obj.kind == "post":
                goals.append(measured)
        vx, vy, omega = world.motion
        flow = [
            round(vx + self.rng.gauss(0.0, 0.01), 4),
            round(vy + self.rng.gauss(0.0, 0.01), 4),
            round(omega + self.rng.gauss(0.0, 0.02), 4),
        ]
        return {"t": round(world.time, 3), "ball": ball, "posts": goals, "flow": flow}


class Laser:
    """A 180 degree laser range finder facing forward, 0.5 degree steps, mounted above the ball."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def scan(self, world: World) -> dict[str, object]:
        start = world.pose.theta - math.pi / 2
        ranges = []
        for i in range(LASER_BEAMS):
            distance = world.raycast(start + i * LASER_STEP, LASER_MAX, ball=False)
            if distance < LASER_MAX:
                distance = max(0.0, distance + self.rng.gauss(0.0, 0.01))
            ranges.append(round(distance, 3))
        return {"t": round(world.time, 3), "angle_min": -90.0, "step": 0.5, "ranges": ranges}


class SonarRing:
    """24 sonars around the robot; each returns the nearest echo along its axis, in metres."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def ranges(self, world: World) -> list[float]:
        out = []
        for i in range(SONAR_COUNT):
            angle = world.pose.theta + i * 2 * math.pi / SONAR_COUNT
            distance = world.raycast(angle, SONAR_MAX)
            out.append(max(0.0, min(SONAR_MAX, distance + self.rng.gauss(0.0, 0.02))))
        return out
