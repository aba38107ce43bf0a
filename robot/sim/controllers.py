"""The microcontrollers on the robot's CAN bus (seed Section 7.2).

* the drive controller takes four wheel speeds (:data:`~mbd.robot.keys.CAN_DRIVE_COMMAND`,
  int16 mm/s) and reports encoder ticks (:data:`~mbd.robot.keys.CAN_ENCODERS`, int16
  ticks since its last frame) every step; :data:`~mbd.robot.keys.CAN_ENCODER_RESET`
  resets its encoder circuit, which clears a hung encoder (the seed's repair);
* the sonar controller reports the ring in six frames of four uint16 mm ranges;
* the kicker charges its capacitor and fires on :data:`~mbd.robot.keys.CAN_KICK`.
"""

from __future__ import annotations

import struct

from mbd.robot.keys import (
    CAN_DRIVE_COMMAND,
    CAN_ENCODER_RESET,
    CAN_ENCODERS,
    CAN_KICK,
    CAN_KICKER_STATUS,
    CAN_SONAR_BASE,
    CAN_SONAR_FRAMES,
)
from mbd.robot.kinematics import TICKS_PER_METRE
from mbd.robot.sim.sensors import SonarRing
from mbd.robot.sim.world import World

__all__ = ["Frame", "DriveController", "SonarController", "KickerController"]

#: A CAN frame: (arbitration id, data).
Frame = tuple[int, bytes]


def _clamp16(value: float) -> int:
    return max(-32768, min(32767, int(round(value))))


class DriveController:
    """Motor speeds in, encoder ticks out."""

    def __init__(self, world: World) -> None:
        self.world = world
        self._residual = [0.0, 0.0, 0.0, 0.0]

    def receive(self, frame: Frame) -> None:
        can_id, data = frame
        if can_id == CAN_DRIVE_COMMAND and len(data) == 8:
            speeds = [v / 1000.0 for v in struct.unpack("<4h", data)]
            self.world.command_wheels(speeds)
        elif can_id == CAN_ENCODER_RESET:
            self.world.faults.encoder_hang.clear()

    def frames(self, dt: float) -> list[Frame]:
        ticks = []
        for i, speed in enumerate(self.world.wheel_speeds):
            exact = speed * dt * TICKS_PER_METRE + self._residual[i]
            count = int(round(exact))
            self._residual[i] = exact - count
            ticks.append(0 if i in self.world.faults.encoder_hang else _clamp16(count))
        return [(CAN_ENCODERS, struct.pack("<4h", *ticks))]


class SonarController:
    """The sonar ring's controller."""

    def __init__(self, world: World, ring: SonarRing) -> None:
        self.world = world
        self.ring = ring

    def frames(self) -> list[Frame]:
        ranges = [min(65535, int(r * 1000)) for r in self.ring.ranges(self.world)]
        return [(CAN_SONAR_BASE + k, struct.pack("<4H", *ranges[4 * k : 4 * k + 4])) for k in range(CAN_SONAR_FRAMES)]


class KickerController:
    """The kicker: charges in two seconds, fires when told (and shoots the ball if it lies in front)."""

    CHARGE_TIME = 2.0

    def __init__(self, world: World | None = None) -> None:
        self.world = world
        self.charge = 0.0  # 0..1
        self.kicks = 0
        self.hits = 0  # kicks that hit the ball

    def receive(self, frame: Frame) -> None:
        can_id, data = frame
        if can_id == CAN_KICK and self.charge >= 1.0:
            self.charge = 0.0
            self.kicks += 1
            if self.world is not None and self.world.kick(data[0] if data else 255):
                self.hits += 1

    def step(self, dt: float) -> None:
        self.charge = min(1.0, self.charge + dt / self.CHARGE_TIME)

    def frames(self) -> list[Frame]:
        volts = int(self.charge * 400)
        return [(CAN_KICKER_STATUS, struct.pack("<BHH", int(self.charge >= 1.0), volts, self.kicks & 0xFFFF))]
