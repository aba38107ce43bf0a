"""CAN: the bridge between the robot's CAN bus and the Zenoh stack (seed Figure 6.4, ``CAN_1``).

It opens the bus with python-can: ``interface="socketcand"`` against the
simulator (``$MBD_ROBOT_CAN_PORT`` on 127.0.0.1), ``socketcan`` on a real robot
(``$MBD_ROBOT_CAN_INTERFACE=socketcan``), with no other change.  Every cycle it
publishes the frames that arrived as one ``CAN_1`` event and sends the frames
that ``MotorSpeeds`` (and kick) calls ask for.

The drive controller sends its encoder frame at the bridge's own rate, so a cycle
that only took what had already arrived would race the controller: with the two
clocks in phase, half the cycles found the frame a millisecond too early and
``CAN_1`` ran at half its declared rate.  A cycle therefore waits for its first
frame for most of a period (:data:`FRAME_WAIT`), then takes what else has come.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import can
import zenoh

from mbd.robot.keys import CAN_CHANNEL, CAN_HOST_ENV, CAN_PORT_ENV, DEFAULT_CAN_PORT
from mbd.robot.services.base import Service, run_service

__all__ = ["CanService", "collect_frames", "open_bus", "main", "FRAME_WAIT", "MAX_FRAMES"]

#: The share of a cycle spent waiting for the cycle's first frame.
FRAME_WAIT = 0.8
#: The most frames one ``CAN_1`` event carries.
MAX_FRAMES = 500


def open_bus() -> can.BusABC:
    """The robot's CAN bus, as the environment says (socketcand on loopback by default)."""
    interface = os.environ.get("MBD_ROBOT_CAN_INTERFACE", "socketcand")
    if interface == "socketcand":
        port = int(os.environ.get(CAN_PORT_ENV, DEFAULT_CAN_PORT))
        host = os.environ.get(CAN_HOST_ENV, "127.0.0.1")
        return can.Bus(interface="socketcand", host=host, port=port, channel=CAN_CHANNEL)
    return can.Bus(interface=interface, channel=os.environ.get("MBD_ROBOT_CAN_CHANNEL", "can0"))


class CanService(Service):
    component = "CAN"
    rate_hz = 20.0

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.bus = open_bus()
        self.serve("MotorSpeeds", self._send)

    def _send(self, request: dict[str, Any]) -> dict[str, Any]:
        sent = 0
        for can_id, data in request.get("frames", []):
            self.bus.send(can.Message(arbitration_id=int(can_id), data=bytes.fromhex(data), is_extended_id=False))
            sent += 1
        return {"ok": True, "sent": sent}

    def step(self) -> None:
        frames = collect_frames(self.bus, FRAME_WAIT / self.rate_hz)
        if frames:
            self.publish("CAN_1", {"frames": frames})

    def close(self) -> None:
        self.bus.shutdown()


def collect_frames(bus: can.BusABC, wait: float) -> list[list[object]]:
    """The frames on ``bus``: the first awaited up to ``wait`` seconds, then those already there.

    At most :data:`MAX_FRAMES`, each ``[arbitration id, data as hex]``; none when
    nothing came within ``wait``.
    """
    frames: list[list[object]] = []
    timeout = wait
    while len(frames) < MAX_FRAMES:
        message = bus.recv(timeout=timeout)
        if message is None:
            break
        frames.append([message.arbitration_id, bytes(message.data).hex()])
        timeout = 0.0
    return frames


def main() -> int:
    return run_service(CanService)


if __name__ == "__main__":
    sys.exit(main())
