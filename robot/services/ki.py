"""KI, the kicker service: the kicker controller's status, and kicks on request.

``in(KI, KickerStatus) = {CAN_1}``.  ``Kick`` calls send a kick frame over CAN.
"""

from __future__ import annotations

import struct
import sys
import time
from typing import Any

import zenoh

from mbd.robot.keys import CAN_KICK, CAN_KICKER_STATUS
from mbd.robot.services.base import FRESH, Service, run_service

__all__ = ["KickerService", "main"]


class KickerService(Service):
    component = "KI"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("CAN_1", every=True)
        self.serve("Kick", self._kick)
        self.status: dict[str, Any] = {}
        self.status_at = -1e9

    def _kick(self, request: dict[str, Any]) -> dict[str, Any]:
        power = max(0, min(255, int(request.get("power", 200))))
        self.call("MotorSpeeds", {"frames": [[CAN_KICK, bytes([power]).hex()]]}, announce=False)
        return {"ok": True, "charged": bool(self.status.get("charged", False))}

    def step(self) -> None:
        now = time.monotonic()

        def take(batch: Any) -> None:
            found = [
                struct.unpack("<BHH", bytes.fromhex(data))
                for can_id, data in batch.get("frames", [])
                if can_id == CAN_KICKER_STATUS
            ]
            for charged, volts, kicks in found:
                self.status = {"charged": bool(charged), "volts": volts, "kicks": kicks}
                self.status_at = now

        self.each("CAN_1", take)
        if now - self.status_at <= FRESH:
            self.publish("KickerStatus", dict(self.status))


def main() -> int:
    return run_service(KickerService)


if __name__ == "__main__":
    sys.exit(main())
