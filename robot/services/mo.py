"""MO, the motion service: drive commands to motor speeds over CAN, odometry from the encoders.

Seed Figure 6.4 and Section 7.2: ``in(MO, MotionDelta) = {CAN_1}``.  Each cycle,
while the drive controller's encoder frames come in (``CAN_1`` fresh), MO
publishes ``MotionDelta`` (the odometry step, the measured wheel speeds and the
commanded ones) and sends the wheel speeds of the last ``DriveCommand`` to the
drive controller (``MotorSpeeds``, a call of CAN).  Without a drive command for
half a second it commands zero.  ``ResetEncoders`` (the query
``robot/motion/reset_encoders``, the model's ``<action type="encoder">``) resets
the encoder circuit over CAN, the seed's repair of a hung encoder (Section 7.2):
the reset frame is sent to the drive controller at once, and the answer is
``{"ok": true, "sent": 1}`` once it has been; any request object is accepted,
anything else is answered ``{"ok": false, ...}``.
"""

from __future__ import annotations

import math
import struct
import sys
import time
from typing import Any

import zenoh

from mbd.robot.keys import CAN_DRIVE_COMMAND, CAN_ENCODER_RESET, CAN_ENCODERS
from mbd.robot.kinematics import TICKS_PER_METRE, body_velocity, wheel_speeds
from mbd.robot.services.base import Service, run_service
from mbd.rpc import get_float

__all__ = ["MotionService", "main"]

COMMAND_TIMEOUT = 0.5
MAX_WHEEL = 1.5  # m/s
MAX_COMMAND = 100.0  # largest |vx|, |vy| (m/s) or |omega| (rad/s) a drive command may ask; wheels are clamped anyway


class MotionService(Service):
    component = "MO"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("CAN_1", every=True)
        self.serve("DriveCommand", self._drive)
        self.serve("ResetEncoders", self._reset)
        self.command = (0.0, 0.0, 0.0)
        self.command_at = -math.inf
        self.last_encoder_at = -math.inf
        self.last_step_at = time.monotonic()
        self.resets = 0

    def _drive(self, request: dict[str, Any]) -> dict[str, Any]:
        vx, vy, omega = (get_float(request, name, 0.0, -MAX_COMMAND, MAX_COMMAND) for name in ("vx", "vy", "omega"))
        self.command = (vx, vy, omega)
        self.command_at = time.monotonic()
        return {"ok": True}

    def _reset(self, request: Any) -> dict[str, Any]:
        if not isinstance(request, dict):
            return {"ok": False, "error": "a ResetEncoders request is a JSON object"}
        self.call("MotorSpeeds", {"frames": [[CAN_ENCODER_RESET, ""]]}, announce=False)
        self.resets += 1
        return {"ok": True, "sent": 1}

    def step(self) -> None:
        now = time.monotonic()
        elapsed = max(1e-3, now - self.last_step_at)
        self.last_step_at = now
        ticks = [0, 0, 0, 0]
        encoder_frames = 0

        def take(batch: Any) -> None:
            nonlocal encoder_frames
            found = [
                struct.unpack("<4h", bytes.fromhex(data))
                for can_id, data in batch.get("frames", [])
                if can_id == CAN_ENCODERS
            ]  # the whole batch is read before any of it counts
            for values in found:
                for i, value in enumerate(values):
                    ticks[i] += value
                encoder_frames += 1

        self.each("CAN_1", take)
        if encoder_frames:
            self.last_encoder_at = now
        if now - self.last_encoder_at > 0.35:
            return  # no drive controller data: no odometry, and no commands to a controller we cannot hear
        distances = [t / TICKS_PER_METRE for t in ticks]
        measured = [d / elapsed for d in distances]
        dx, dy, dtheta = body_velocity(distances)
        commanded = self.command if now - self.command_at <= COMMAND_TIMEOUT else (0.0, 0.0, 0.0)
        wheels = [max(-MAX_WHEEL, min(MAX_WHEEL, w)) for w in wheel_speeds(*commanded)]
        self.publish(
            "MotionDelta",
            {
                "delta": [round(dx, 5), round(dy, 5), round(dtheta, 5)],
                "dt": round(elapsed, 4),
                "wheels": [round(w, 4) for w in measured],
                "command": [round(w, 4) for w in wheels],
            },
        )
        frames = [[CAN_DRIVE_COMMAND, struct.pack("<4h", *(int(round(w * 1000)) for w in wheels)).hex()]]
        self.call("MotorSpeeds", {"frames": frames})


def main() -> int:
    return run_service(MotionService)


if __name__ == "__main__":
    sys.exit(main())
