"""BE, the behaviour engine: executes the planner's current action (seed Chapters 2 and 4).

Actions come as ``Action`` calls; the answer tells whether the action is done:

* ``{"action": "goto", "x": .., "y": ..}``: turn towards the target, then drive,
  slowing to 0.2 m/s near it;
* ``{"action": "move", "x": .., "y": .., ["heading": ..]}``: drive there sideways
  as well (the robot's four omni-wheels, seed Section 7.2), turning to
  ``heading`` on the way; slows down to stop on the spot;
* ``{"action": "kick", "power": .., "serial": ..}``: stand still and fire the
  kicker once per ``serial`` (KI's ``Kick`` call, over CAN);
* ``{"action": "wait"}`` or ``{"action": "stop"}``: stand still.

Each cycle, while the world state is fresh (``in(BE, DriveCommand) = {WorldState}``),
BE computes the drive command and calls MO's ``DriveCommand``.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import zenoh

from mbd.robot.services.base import Service, run_service

__all__ = ["BehaviourEngine", "drive_towards", "move_to", "main"]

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


MOVE_ARRIVED = 0.04  # m
MOVE_HEADING = 0.04  # rad
MOVE_GAIN = 1.2
MOVE_MAX = 0.6  # m/s


def move_to(pose: list[float], x: float, y: float, heading: float | None) -> tuple[float, float, float, bool]:
    """(vx, vy, omega, arrived) in the robot frame: omnidirectional, towards (x, y) and ``heading``."""
    px, py, theta = pose
    dx, dy = x - px, y - py
    distance = math.hypot(dx, dy)
    turn = 0.0 if heading is None else math.atan2(math.sin(heading - theta), math.cos(heading - theta))
    if distance < MOVE_ARRIVED and abs(turn) < MOVE_HEADING:
        return 0.0, 0.0, 0.0, True
    speed = min(MOVE_MAX, MOVE_GAIN * distance)
    wx, wy = (dx / distance * speed, dy / distance * speed) if distance > 1e-9 else (0.0, 0.0)
    c, s = math.cos(theta), math.sin(theta)
    omega = max(-MAX_TURN, min(MAX_TURN, TURN_GAIN * turn))
    return c * wx + s * wy, -s * wx + c * wy, omega, False


class BehaviourEngine(Service):
    component = "BE"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("WorldState")
        self.serve("Action", self._execute)
        self.action: dict[str, Any] = {"action": "wait"}
        self.done = False
        self.kicked_serial: Any = None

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
        elif self.action.get("action") == "move":
            heading = self.action.get("heading")
            vx, vy, omega, arrived = move_to(
                state["pose"],
                float(self.action["x"]),
                float(self.action["y"]),
                None if heading is None else float(heading),
            )
            self.done = arrived
        elif self.action.get("action") == "kick":
            serial = self.action.get("serial")
            if serial != self.kicked_serial:
                self.kicked_serial = serial
                self.call("Kick", {"power": int(self.action.get("power", 255))})
            self.done = True
        self.call("DriveCommand", {"vx": round(vx, 4), "vy": round(vy, 4), "omega": round(omega, 4)})


def main() -> int:
    return run_service(BehaviourEngine)


if __name__ == "__main__":
    sys.exit(main())
