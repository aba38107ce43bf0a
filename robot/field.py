"""The soccer field's layout: its size, the goals, the ball's spot and the fixed obstacles.

One place for what the simulator builds its world from and what the planner
knows as its map (the robot's prior knowledge of the field, seed Section 5.1's
"continuous model of the real environment").
"""

from __future__ import annotations

__all__ = [
    "FIELD_HALF_LENGTH",
    "FIELD_HALF_WIDTH",
    "WALL_MARGIN",
    "GOAL_HALF_WIDTH",
    "BALL_START",
    "OBSTACLES",
    "GOAL_POSTS",
    "OBSTACLE_RADIUS",
    "POST_RADIUS",
]

FIELD_HALF_LENGTH = 6.0
FIELD_HALF_WIDTH = 4.0
WALL_MARGIN = 0.5  # walls stand this far outside the field lines
GOAL_HALF_WIDTH = 1.0
BALL_START = (0.0, 2.5)
OBSTACLE_RADIUS = 0.25
POST_RADIUS = 0.06
OBSTACLES = ((0.0, -2.5), (-4.0, 2.5), (4.0, -2.5))
GOAL_POSTS = tuple((side * FIELD_HALF_LENGTH, post * GOAL_HALF_WIDTH) for side in (-1.0, 1.0) for post in (-1.0, 1.0))
