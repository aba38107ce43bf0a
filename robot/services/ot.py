"""OT, the object tracker: ball and goal-post measurements from the camera (seed Figure 6.4).

The seed's example rule is ``not AB(OT) and ok(Firewire) implies
ok(ObjectMeasurement)``; here the camera's raw link is hardware, so
``in(OT, ObjectMeasurement)`` is empty.  The ball is tracked with an
exponential filter over its range and bearing.
"""

from __future__ import annotations

import math
import sys

import zenoh

from mbd.robot.keys import SIM_CAMERA
from mbd.robot.services.base import Service, run_service

__all__ = ["ObjectTracker", "main"]

SMOOTHING = 0.5


class ObjectTracker(Service):
    component = "OT"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("camera", key=SIM_CAMERA)
        self.ball: list[float] | None = None

    def step(self) -> None:
        frame = self.inbox.fresh("camera")
        if frame is None:
            return
        seen = frame.get("ball")
        if seen is None:
            self.ball = None
        elif self.ball is None:
            self.ball = list(seen)
        else:
            r = self.ball[0] + SMOOTHING * (seen[0] - self.ball[0])
            turn = math.atan2(math.sin(seen[1] - self.ball[1]), math.cos(seen[1] - self.ball[1]))
            self.ball = [r, self.ball[1] + SMOOTHING * turn]
        ball = None if self.ball is None else {"range": round(self.ball[0], 3), "bearing": round(self.ball[1], 4)}
        self.publish("ObjectMeasurement", {"ball": ball, "posts": frame.get("posts", [])})


def main() -> int:
    return run_service(ObjectTracker)


if __name__ == "__main__":
    sys.exit(main())
