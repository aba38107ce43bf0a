"""GL, the goal locator: goal posts found in the laser scan (seed Figure 6.4, ``(LASER, GL)``).

``in(GL, GoalMeasurement) = {LaserScan}``.  The scan is split into clusters at
range jumps; a narrow cluster (under 0.25 m wide) is a post candidate, and two
candidates 2 m apart (within 0.3 m) are a goal.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import zenoh

from mbd.robot.services.base import Service, run_service

__all__ = ["GoalLocator", "clusters", "main"]

JUMP = 0.3
GOAL_WIDTH = 2.0


def clusters(ranges: list[float], angle_min: float, step: float, max_range: float = 7.9) -> list[dict[str, float]]:
    """Clusters of consecutive beams without a range jump: centre range, bearing (rad), width (m)."""
    found: list[dict[str, float]] = []
    current: list[tuple[float, float]] = []

    def close() -> None:
        if current:
            r = sum(p[0] for p in current) / len(current)
            b = sum(p[1] for p in current) / len(current)
            width = r * abs(current[-1][1] - current[0][1])
            found.append({"range": round(r, 3), "bearing": round(b, 4), "width": round(width, 3)})

    previous = None
    for i, r in enumerate(ranges):
        bearing = math.radians(angle_min + i * step)
        if r >= max_range:
            close()
            current, previous = [], None
            continue
        if previous is not None and abs(r - previous) > JUMP:
            close()
            current = []
        current.append((r, bearing))
        previous = r
    close()
    return found


class GoalLocator(Service):
    component = "GL"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("LaserScan")

    def step(self) -> None:
        scan = self.inbox.fresh("LaserScan")
        if scan is None:
            return
        found = clusters(scan["ranges"], scan["angle_min"], scan["step"])
        posts = [c for c in found if c["width"] < 0.25]
        goal: dict[str, Any] | None = None
        for i, a in enumerate(posts):
            for b in posts[i + 1 :]:
                ax, ay = a["range"] * math.cos(a["bearing"]), a["range"] * math.sin(a["bearing"])
                bx, by = b["range"] * math.cos(b["bearing"]), b["range"] * math.sin(b["bearing"])
                if abs(math.hypot(ax - bx, ay - by) - GOAL_WIDTH) < 0.3:
                    cx, cy = (ax + bx) / 2, (ay + by) / 2
                    goal = {"range": round(math.hypot(cx, cy), 3), "bearing": round(math.atan2(cy, cx), 4)}
        self.publish("GoalMeasurement", {"posts": posts, "goal": goal, "clusters": len(found)})


def main() -> int:
    return run_service(GoalLocator)


if __name__ == "__main__":
    sys.exit(main())
