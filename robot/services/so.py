"""SO, the sonar service: the ring of 24 sonars from the sonar controller's CAN frames.

``in(SO, SonarScan) = {CAN_1}``: a scan is published while all six sonar frames
keep arriving.
"""

from __future__ import annotations

import struct
import sys
import time
from typing import Any

import zenoh

from mbd.robot.keys import CAN_SONAR_BASE, CAN_SONAR_FRAMES
from mbd.robot.services.base import FRESH, Service, run_service

__all__ = ["SonarService", "main"]


class SonarService(Service):
    component = "SO"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("CAN_1", every=True)
        self.ranges = [0.0] * (4 * CAN_SONAR_FRAMES)
        self.frame_at = [-1e9] * CAN_SONAR_FRAMES

    def step(self) -> None:
        now = time.monotonic()

        def take(batch: Any) -> None:
            found = [
                (can_id - CAN_SONAR_BASE, struct.unpack("<4H", bytes.fromhex(data)))
                for can_id, data in batch.get("frames", [])
                if 0 <= can_id - CAN_SONAR_BASE < CAN_SONAR_FRAMES
            ]
            for k, values in found:
                self.ranges[4 * k : 4 * k + 4] = [v / 1000.0 for v in values]
                self.frame_at[k] = now

        self.each("CAN_1", take)
        if all(now - at <= FRESH for at in self.frame_at):
            self.publish("SonarScan", {"ranges": self.ranges, "min": min(self.ranges)})


def main() -> int:
    return run_service(SonarService)


if __name__ == "__main__":
    sys.exit(main())
