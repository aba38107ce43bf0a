"""PL, a simple planner: patrols between two points, waiting at each (the full planner of Chapters 4 and 5 comes later).

While the world state is fresh (``in(PL, Action) = {WorldState}``) it calls BE's
``Action`` every cycle with the current step of its plan; a ``goto`` step ends
when BE answers that it is done, a ``wait`` step after two seconds.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import zenoh

from robot.services.base import Service, run_service

__all__ = ["Planner", "PATROL", "main"]

PATROL: tuple[dict[str, Any], ...] = (
    {"action": "goto", "x": 2.0, "y": 0.0},
    {"action": "wait", "seconds": 2.0},
    {"action": "goto", "x": -2.0, "y": 0.0},
    {"action": "wait", "seconds": 2.0},
)


class Planner(Service):
    component = "PL"
    module = "robot.services.pl"
    rate_hz = 10.0

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("WorldState")
        self.index = 0
        self.step_started = time.monotonic()
        self.step_done = False

    def _answer(self, reply: Any) -> None:
        # runs on a Zenoh thread: only record
        if isinstance(reply, dict) and reply.get("done") and reply.get("step") == self.index:
            self.step_done = True

    def step(self) -> None:
        if self.inbox.fresh("WorldState") is None:
            return
        current = PATROL[self.index]
        now = time.monotonic()
        finished = self.step_done if current["action"] == "goto" else now - self.step_started >= current["seconds"]
        if finished:
            self.index = (self.index + 1) % len(PATROL)
            current = PATROL[self.index]
            self.step_started = now
            self.step_done = False
        self.call("Action", {"step": self.index, **current}, on_reply=self._answer)


def main() -> int:
    return run_service(Planner)


if __name__ == "__main__":
    sys.exit(main())
