"""The soccer robot's knowledge base Π, its predicates grounded from WM's world state, its behaviours.

The planner service (:mod:`mbd.robot.services.pl`) runs :class:`~mbd.robot.planning.executor.Agent`
with what this module defines, so that all of it is tested without a robot:

* the task: ``examples/msl-domain.pddl`` and ``examples/msl-problem.pddl``;
* Π (eq. 4.8), in order of preference (the heuristic ``select``):

  ====== ================================================ ============================ =====================================
  name   precondition C_i                                  goal G_i                     invariant inv_i
  ====== ================================================ ============================ =====================================
  kick   visible, in_reach, aligned, not blocked(env)      kicked(ball)                 not blocked(env)
  watch  kicked(ball), not blocked(env)                    not kicked(ball)             not blocked(env)
  get    visible(ball), not blocked(env)                   in_reach(ball), aligned(ball) visible(ball), not blocked(env)
  find   not visible(ball), not blocked(env)               visible(ball)                not blocked(env)
  patrol true (the fallback)                               at(east), then at(west)      blocked(env) or not visible(ball)
  ====== ================================================ ============================ =====================================

  A finding of the supervisor that names the environment (seed Section 7.4: the
  robot is blocked) makes ``blocked(env)`` true for :data:`BLOCKED_HOLD` seconds:
  it breaks the invariant of the running plan, which is aborted, and the loop
  backs off to the fallback patrol until the finding has passed.
* the grounding (Section 5.2, with the shared hysteresis): ``in_reach(ball)``
  from the distance to the ball, ``aligned(ball)`` from how far the robot is
  from its kicking spot, ``kicked(ball)`` from the ball's speed, ``at(p)`` from
  the distance to a place; ``visible(ball)`` is whether WM has the ball;
* the behaviours: each ground action as a request to BE's ``Action`` call
  (``watch`` stands still while the kicked ball rolls), driving round the field's
  known obstacles (:mod:`mbd.robot.field`) with a clearance the laser's obstacle
  predicate never sees while the robot moves.
"""

from __future__ import annotations

import math
from collections import deque
from importlib.resources import files
from typing import Any, Mapping

from mbd.robot.field import FIELD_HALF_LENGTH, FIELD_HALF_WIDTH, GOAL_POSTS, OBSTACLES
from mbd.robot.planning.executor import ActionKind, ActionSpec, PlanningProblem
from mbd.robot.planning.grounding import GroundedPredicate, Grounding
from mbd.robot.planning.strips import GroundAction, Task

__all__ = [
    "msl_task",
    "knowledge_base",
    "SPECS",
    "PLACES",
    "OPPONENT_GOAL",
    "BLOCKED_HOLD",
    "KICK_DISTANCE",
    "kick_spot",
    "alignment_error",
    "MslGrounding",
    "behaviour_for",
    "safe_waypoint",
]

EXAMPLES = files("mbd.robot.planning") / "examples"
OPPONENT_GOAL = (6.0, 0.0)
PLACES = {"west": (-3.0, -1.0), "east": (3.0, -1.0)}
FIELD_CENTRE = (0.0, 0.0)
KICK_DISTANCE = 0.40  # m, robot centre to ball centre when lined up
BLOCKED_HOLD = 8.0  # s, how long a finding of a blocked robot is believed
BALL_SPEED_WINDOW = 0.5  # s, the ball's speed is its displacement over this window

SPECS: dict[str, ActionSpec] = {
    "search": ActionSpec(ActionKind.DURATIVE),
    "approach": ActionSpec(ActionKind.DURATIVE),
    "line_up": ActionSpec(ActionKind.DURATIVE),
    "kick": ActionSpec(ActionKind.DISCRETE, 1.0),
    "goto": ActionSpec(ActionKind.DURATIVE),
    "watch": ActionSpec(ActionKind.DURATIVE),
}


def msl_task() -> Task:
    """The soccer robot's ground task (the PDDL parser is imported here, on first use)."""
    from mbd.robot.planning.reader import load_task

    return load_task(str(EXAMPLES / "msl-domain.pddl"), str(EXAMPLES / "msl-problem.pddl"))


def knowledge_base() -> list[PlanningProblem]:
    """Π of the soccer robot, most preferred first."""
    free = "not blocked(env)"
    return [
        PlanningProblem(
            "kick",
            goal="kicked(ball)",
            precondition=f"visible(ball) and in_reach(ball) and aligned(ball) and {free}",
            invariant=free,
        ),
        PlanningProblem("watch", goal="not kicked(ball)", precondition=f"kicked(ball) and {free}", invariant=free),
        PlanningProblem(
            "get",
            goal="in_reach(ball) and aligned(ball)",
            precondition=f"visible(ball) and {free}",
            invariant=f"visible(ball) and {free}",
        ),
        PlanningProblem("find", goal="visible(ball)", precondition=f"not visible(ball) and {free}", invariant=free),
        PlanningProblem("patrol-east", goal="at(east)", invariant="blocked(env) or not visible(ball)"),
        PlanningProblem("patrol-west", goal="at(west)", invariant="blocked(env) or not visible(ball)"),
    ]


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def kick_spot(ball: tuple[float, float], goal: tuple[float, float] = OPPONENT_GOAL) -> tuple[float, float, float]:
    """(x, y, heading): behind the ball on the line from the goal through it, facing the goal."""
    heading = math.atan2(goal[1] - ball[1], goal[0] - ball[0])
    return ball[0] - KICK_DISTANCE * math.cos(heading), ball[1] - KICK_DISTANCE * math.sin(heading), heading


def alignment_error(pose: tuple[float, float, float], ball: tuple[float, float]) -> float:
    """How far the robot is from kicking: 1.0 at 15 cm off the spot, or 0.15 rad off the heading,
    or the ball 0.3 rad off the robot's axis (the largest of the three)."""
    x, y, heading = kick_spot(ball)
    bearing = _wrap(math.atan2(ball[1] - pose[1], ball[0] - pose[0]) - pose[2])
    return max(math.hypot(x - pose[0], y - pose[1]) / 0.15, abs(_wrap(heading - pose[2])) / 0.15, abs(bearing) / 0.3)


class MslGrounding:
    """``obs(t)`` for the soccer robot from WM's ``WorldState`` and the supervisor's findings."""

    def __init__(self, reach: float = 1.0, reach_hysteresis: float = 0.2) -> None:
        self.grounding = Grounding(
            [
                GroundedPredicate("in_reach(ball)", reach, reach_hysteresis),
                GroundedPredicate("aligned(ball)", 1.0, 0.4),
                GroundedPredicate("kicked(ball)", 0.6, 0.2, when="above"),
                *(GroundedPredicate(f"at({name})", 0.4, 0.15) for name in PLACES),
            ]
        )
        self.state: Mapping[str, Any] | None = None
        self.blocked_until = -math.inf
        self.peer_blocked_until: dict[str, float] = {}
        self._ball_track: deque[tuple[float, float, float]] = deque(maxlen=64)

    def note_peer_finding(self, robot: str, diagnoses: Any, now: float) -> bool:
        """Another robot's finding: information about the world, never a fault of this robot.

        Kept for :data:`BLOCKED_HOLD` seconds (:meth:`peers_blocked`); ``blocked(env)``
        stays this robot's own.  True when the finding names the environment.
        """
        if any("env" in diagnosis for diagnosis in diagnoses or ()):
            self.peer_blocked_until[robot] = now + BLOCKED_HOLD
            return True
        return False

    def peers_blocked(self, now: float) -> list[str]:
        """The other robots whose recent findings say their environment blocks them, by name."""
        return sorted(robot for robot, until in self.peer_blocked_until.items() if now < until)

    def note_finding(self, diagnoses: Any, now: float) -> bool:
        """A supervisor finding; True (and ``blocked(env)`` for a while) when it names the environment."""
        if any("env" in diagnosis for diagnosis in diagnoses or ()):
            self.blocked_until = now + BLOCKED_HOLD
            return True
        return False

    def note_state(self, state: Mapping[str, Any], now: float) -> None:
        self.state = state
        ball = state.get("ball")
        if ball:
            self._ball_track.append((now, float(ball[0]), float(ball[1])))
        else:
            self._ball_track.clear()

    def _ball_speed(self, now: float) -> float | None:
        track = [t for t in self._ball_track if now - t[0] <= BALL_SPEED_WINDOW + 0.2]
        if len(track) < 2 or track[-1][0] - track[0][0] < BALL_SPEED_WINDOW / 2:
            return None
        (t0, x0, y0), (t1, x1, y1) = track[0], track[-1]
        return math.hypot(x1 - x0, y1 - y0) / (t1 - t0)

    def observe(self, now: float) -> dict[str, bool]:
        state = self.state or {}
        pose = state.get("pose")
        ball = state.get("ball")
        measurements: dict[str, float | None] = {}
        if pose is not None and ball:
            measurements["in_reach(ball)"] = math.hypot(ball[0] - pose[0], ball[1] - pose[1])
            measurements["aligned(ball)"] = alignment_error((pose[0], pose[1], pose[2]), (ball[0], ball[1]))
            measurements["kicked(ball)"] = self._ball_speed(now)
        if pose is not None:
            for name, (px, py) in PLACES.items():
                measurements[f"at({name})"] = math.hypot(px - pose[0], py - pose[1])
        obs = self.grounding.ground(measurements)
        obs["visible(ball)"] = bool(ball)
        obs["blocked(env)"] = now < self.blocked_until
        return obs


#: Clearance kept from the centre of a known obstacle and of a goal post (m): the laser's
#: obstacle predicate (0.5 m ahead) never sees them while the robot moves.
OBSTACLE_CLEARANCE = 1.0
POST_CLEARANCE = 0.9
#: Move targets stay inside these bounds (the robot's radius inside the walls).
X_LIMIT = FIELD_HALF_LENGTH + 0.2
Y_LIMIT = FIELD_HALF_WIDTH + 0.2


def safe_waypoint(position: tuple[float, float], target: tuple[float, float]) -> tuple[float, float]:
    """Where to drive now to reach ``target`` around the field's known obstacles.

    The first obstacle (from the robot on) whose clearance the straight path would
    break gives a via point beside it, on the side the path passes; a robot already
    inside a clearance first backs out of it.
    """
    tx = max(-X_LIMIT, min(X_LIMIT, target[0]))
    ty = max(-Y_LIMIT, min(Y_LIMIT, target[1]))
    px, py = position
    dx, dy = tx - px, ty - py
    length2 = dx * dx + dy * dy
    nearest: tuple[float, float, float, float, float] | None = None  # t, ox, oy, cx, cy
    for (ox, oy), clearance in [(o, OBSTACLE_CLEARANCE) for o in OBSTACLES] + [(p, POST_CLEARANCE) for p in GOAL_POSTS]:
        if math.hypot(px - ox, py - oy) < clearance - 0.05:
            away = math.atan2(py - oy, px - ox)
            return ox + (clearance + 0.1) * math.cos(away), oy + (clearance + 0.1) * math.sin(away)
        if length2 < 1e-9:
            continue
        t = max(0.0, min(1.0, ((ox - px) * dx + (oy - py) * dy) / length2))
        cx, cy = px + t * dx, py + t * dy
        if math.hypot(cx - ox, cy - oy) < clearance and (nearest is None or t < nearest[0]):
            nearest = (t, ox, oy, cx, cy)
    if nearest is None:
        return tx, ty
    _, ox, oy, cx, cy = nearest
    side = math.atan2(cy - oy, cx - ox) if math.hypot(cx - ox, cy - oy) > 1e-6 else math.atan2(dx, -dy)
    clearance = OBSTACLE_CLEARANCE + 0.2
    return ox + clearance * math.cos(side), oy + clearance * math.sin(side)


def _move(state: Mapping[str, Any], x: float, y: float, heading: float | None = None) -> dict[str, Any]:
    pose = state.get("pose")
    if pose is not None:
        wx, wy = safe_waypoint((float(pose[0]), float(pose[1])), (x, y))
        if math.hypot(wx - x, wy - y) > 1e-6:
            heading = None  # on the way round an obstacle: the final heading later
        x, y = wx, wy
    request: dict[str, Any] = {"action": "move", "x": round(x, 3), "y": round(y, 3)}
    if heading is not None:
        request["heading"] = round(heading, 3)
    return request


def behaviour_for(action: GroundAction | None, state: Mapping[str, Any] | None, serial: int = 0) -> dict[str, Any]:
    """The request to BE's ``Action`` call that carries out ``action`` now (``stop`` for none)."""
    if action is None or state is None:
        return {"action": "stop"}
    ball = state.get("ball")
    if action.schema == "search":
        return _move(state, *FIELD_CENTRE)
    if action.schema in ("approach", "line_up"):
        if not ball:
            return {"action": "stop"}
        x, y, heading = kick_spot((float(ball[0]), float(ball[1])))
        return _move(state, x, y, heading)
    if action.schema == "kick":
        return {"action": "kick", "power": 255, "serial": serial}
    if action.schema == "goto":
        return _move(state, *PLACES[action.args[0]])
    return {"action": "stop"}
