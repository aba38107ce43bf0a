"""BE, the behaviour engine: executes the planner's current action (seed Chapters 2 and 4).

Actions come as ``Action`` calls: ``{"action": "goto", "x": .., "y": ..}`` or
``{"action": "wait"}``; the answer tells whether the action is done.  Each
cycle, while the world state is fresh (``in(BE, DriveCommand) = {WorldState}``),
BE computes the drive command (turn towards the target, then drive, slowing to
0.2 m/s near it) and calls MO's ``DriveCommand``.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import zenoh

from robot.services.base import Service, run_service

__all__ = ["BehaviourEngine", "drive_towards", "main"]

ARRIVED = 0.15
MAX_SPEED = 0.5
MIN_SPEED = 0.2
TURN_GAIN = 1.5
MAX_TURN = 1.0


def drive_towards(pose: list[float], x: float, y: float) -> tuple[float, float, float, bool]:
    """(vx, vy, omega, arrived) in the robot frame that take the robot from ``pose`` to (x, y)."""
    px, py, theta = pose
    dx, dy = x - px, y - py
    distance = math.hypot(dx, dy)
    if distance < ARRIVED:
        return 0.0, 0.0, 0.0, True
    error = math.atan2(math.sin(math.atan2(dy, dx) - theta), math.cos(math.atan2(dy, dx) - theta))
    omega = max(-MAX_TURN, min(MAX_TURN, TURN_GAIN * error))
    if abs(error) > 0.5:
        return 0.0, 0.0, omega, False
    return max(MIN_SPEED, min(MAX_SPEED, distance)), 0.0, omega, False


class BehaviourEngine(Service):
    component = "BE"
    module = "robot.services.be"
    rate_hz = 10.0

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("WorldState")
        self.serve("Action", self._execute)
        self.action: dict[str, Any] = {"action": "wait"}
        self.done = False

    def _execute(self, request: dict[str, Any]) -> dict[str, Any]:
        if request != self.action:
            self.action = dict(request)
            self.done = False
        return {"ok": True, "step": self.action.get("step"), "action": self.action.get("action"), "done": self.done}

    def step(self) -> None:
        state = self.inbox.fresh("WorldState")
        if state is None:
            return
        vx = vy = omega = 0.0
        if self.action.get("action") == "goto":
            vx, vy, omega, arrived = drive_towards(state["pose"], float(self.action["x"]), float(self.action["y"]))
            self.done = self.done or arrived
            if self.done:
                vx = vy = omega = 0.0
        self.call("DriveCommand", {"vx": round(vx, 4), "vy": round(vy, 4), "omega": round(omega, 4)})


def main() -> int:
    return run_service(BehaviourEngine)


if __name__ == "__main__":
    sys.exit(main())
