"""The 2D field, its objects and the robot's drive, with the hardware and environment faults.

Seed Section 7.2: four omni-wheels, four motors and wheel encoders.  Section 7.3's
faults are switches here: an encoder circuit that hangs (reports zero while the
wheels turn), a dead motor, an obstacle that blocks the robot (the wheels slip,
the robot stands), the robot carried away (it moves without its wheels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mbd.robot.field import (
    BALL_START,
    FIELD_HALF_LENGTH,
    FIELD_HALF_WIDTH,
    GOAL_HALF_WIDTH,
    GOAL_POSTS,
    OBSTACLE_RADIUS,
    OBSTACLES,
    POST_RADIUS,
    WALL_MARGIN,
)
from mbd.robot.kinematics import body_velocity

__all__ = [
    "Circle",
    "Pose",
    "Faults",
    "World",
    "FIELD_HALF_LENGTH",
    "FIELD_HALF_WIDTH",
    "ROBOT_RADIUS",
    "GOAL_HALF_WIDTH",
    "BALL_START",
    "KICK_REACH",
    "KICK_ANGLE",
    "KICK_SPEED",
]

ROBOT_RADIUS = 0.25
MOTOR_TIME_CONSTANT = 0.1  # seconds, first-order lag of a wheel's speed
COMMAND_WATCHDOG = 0.5  # seconds without a drive command until the controller stops the motors
CARRY_SPEED = 0.4  # m/s, the speed at which a person carries the robot
BALL_DECELERATION = 0.8  # m/s^2, rolling friction
KICK_REACH = 0.65  # m, robot centre to ball centre, for the kicker to hit the ball
KICK_ANGLE = 0.45  # rad, largest bearing of the ball the kicker hits
KICK_SPEED = 3.0  # m/s at full power


@dataclass
class Circle:
    """A round object on the field: ball, goal post or obstacle."""

    x: float
    y: float
    radius: float
    kind: str


@dataclass
class Pose:
    x: float = -2.0
    y: float = 0.0
    theta: float = 0.0


@dataclass
class Faults:
    """The simulator's fault switches (seed Section 7.3)."""

    encoder_hang: set[int] = field(default_factory=set)  # wheel indices whose encoder reports zero
    dead_motor: set[int] = field(default_factory=set)  # wheel indices whose motor does not turn
    blocked: bool = False
    carried: bool = False
    blocker: Circle | None = None

    def describe(self) -> dict[str, object]:
        return {
            "encoder_hang": sorted(self.encoder_hang),
            "dead_motor": sorted(self.dead_motor),
            "blocked": self.blocked,
            "carried": self.carried,
        }


def _field_objects() -> list[Circle]:
    objects = [Circle(BALL_START[0], BALL_START[1], 0.11, "ball")]
    objects += [Circle(x, y, POST_RADIUS, "post") for x, y in GOAL_POSTS]
    objects += [Circle(x, y, OBSTACLE_RADIUS, "obstacle") for x, y in OBSTACLES]
    return objects


class World:
    """The field with its objects and the robot, advanced in fixed steps."""

    def __init__(self) -> None:
        self.pose = Pose()
        self.objects = _field_objects()
        self.faults = Faults()
        self.wheel_targets = [0.0, 0.0, 0.0, 0.0]  # m/s, last command of the drive controller
        self.wheel_speeds = [0.0, 0.0, 0.0, 0.0]  # m/s, actual
        self.last_command_at = -math.inf
        self.motion = (0.0, 0.0, 0.0)  # true motion over ground in the robot frame (vx, vy, omega)
        self.time = 0.0
        self.carry_direction = 1.0
        self.ball_velocity = (0.0, 0.0)  # m/s, world frame
        self.goals = 0  # balls that crossed the opponent's goal line (x = +FIELD_HALF_LENGTH)

    @property
    def ball(self) -> Circle:
        return next(obj for obj in self.objects if obj.kind == "ball")

    def kick(self, power: int) -> bool:
        """The kicker fires: the ball, if it lies in front of the robot within reach, is shot forward."""
        ball = self.ball
        dx, dy = ball.x - self.pose.x, ball.y - self.pose.y
        bearing = math.atan2(
            math.sin(math.atan2(dy, dx) - self.pose.theta), math.cos(math.atan2(dy, dx) - self.pose.theta)
        )
        if math.hypot(dx, dy) > KICK_REACH or abs(bearing) > KICK_ANGLE:
            return False
        speed = KICK_SPEED * max(0, min(255, power)) / 255.0
        self.ball_velocity = (speed * math.cos(self.pose.theta), speed * math.sin(self.pose.theta))
        return True

    def _roll_ball(self, dt: float) -> None:
        vx, vy = self.ball_velocity
        speed = math.hypot(vx, vy)
        if speed <= 0.0:
            return
        ball = self.ball
        ball.x += vx * dt
        ball.y += vy * dt
        if abs(ball.x) > FIELD_HALF_LENGTH or abs(ball.y) > FIELD_HALF_WIDTH:
            # out of play (or a goal, at x = +FIELD_HALF_LENGTH between the posts): the ball back to its spot
            if ball.x > FIELD_HALF_LENGTH and abs(ball.y) < GOAL_HALF_WIDTH:
                self.goals += 1
            ball.x, ball.y = BALL_START
            self.ball_velocity = (0.0, 0.0)
            return
        slower = max(0.0, speed - BALL_DECELERATION * dt)
        self.ball_velocity = (vx * slower / speed, vy * slower / speed) if speed > 0 else (0.0, 0.0)

    # -- actuation ---------------------------------------------------------
    def command_wheels(self, speeds: list[float]) -> None:
        self.wheel_targets = list(speeds)
        self.last_command_at = self.time

    def circles(self) -> list[Circle]:
        if self.faults.blocker is not None:
            return self.objects + [self.faults.blocker]
        return self.objects

    def set_blocked(self, on: bool) -> None:
        """Put an obstacle right in front of the robot and hold it there (or take it away)."""
        self.faults.blocked = on
        if on:
            ahead = ROBOT_RADIUS + 0.2
            self.faults.blocker = Circle(
                self.pose.x + ahead * math.cos(self.pose.theta),
                self.pose.y + ahead * math.sin(self.pose.theta),
                0.15,
                "obstacle",
            )
        else:
            self.faults.blocker = None

    # -- physics -----------------------------------------------------------
    def step(self, dt: float) -> None:
        self.time += dt
        self._roll_ball(dt)
        watchdog = self.time - self.last_command_at > COMMAND_WATCHDOG
        gain = min(1.0, dt / MOTOR_TIME_CONSTANT)
        for i in range(4):
            target = 0.0 if watchdog or i in self.faults.dead_motor else self.wheel_targets[i]
            self.wheel_speeds[i] += (target - self.wheel_speeds[i]) * gain
            if i in self.faults.dead_motor:
                self.wheel_speeds[i] = 0.0
        if self.faults.carried:
            self._carry(dt)
            return
        vx, vy, omega = body_velocity(self.wheel_speeds)
        if self.faults.blocked:
            self.motion = (0.0, 0.0, 0.0)  # the wheels slip, the robot stands
            return
        c, s = math.cos(self.pose.theta), math.sin(self.pose.theta)
        nx = self.pose.x + (c * vx - s * vy) * dt
        ny = self.pose.y + (s * vx + c * vy) * dt
        self.pose.theta = (self.pose.theta + omega * dt + math.pi) % (2 * math.pi) - math.pi
        if self._free(nx, ny):
            self.pose.x, self.pose.y = nx, ny
            self.motion = (vx, vy, omega)
        else:
            self.motion = (0.0, 0.0, omega)

    def _carry(self, dt: float) -> None:
        ny = self.pose.y + self.carry_direction * CARRY_SPEED * dt
        if abs(ny) > FIELD_HALF_WIDTH - ROBOT_RADIUS:
            self.carry_direction = -self.carry_direction
            ny = self.pose.y
        dy_world = ny - self.pose.y
        self.pose.y = ny
        c, s = math.cos(self.pose.theta), math.sin(self.pose.theta)
        vy_world = dy_world / dt
        self.motion = (s * vy_world, c * vy_world, 0.0)

    def _free(self, x: float, y: float) -> bool:
        limit_x = FIELD_HALF_LENGTH + WALL_MARGIN - ROBOT_RADIUS
        limit_y = FIELD_HALF_WIDTH + WALL_MARGIN - ROBOT_RADIUS
        if abs(x) > limit_x or abs(y) > limit_y:
            return False
        for obj in self.circles():
            if obj.kind == "ball":
                continue
            if math.hypot(obj.x - x, obj.y - y) < obj.radius + ROBOT_RADIUS:
                return False
        return True

    def raycast(self, angle: float, max_range: float, ball: bool = True) -> float:
        """Distance from the robot's centre along world angle ``angle`` to the nearest surface
        (``ball=False``: a sensor mounted above the ball does not see it)."""
        ox, oy = self.pose.x, self.pose.y
        dx, dy = math.cos(angle), math.sin(angle)
        best = max_range
        hx = FIELD_HALF_LENGTH + WALL_MARGIN
        hy = FIELD_HALF_WIDTH + WALL_MARGIN
        if dx > 1e-9:
            best = min(best, (hx - ox) / dx)
        elif dx < -1e-9:
            best = min(best, (-hx - ox) / dx)
        if dy > 1e-9:
            best = min(best, (hy - oy) / dy)
        elif dy < -1e-9:
            best = min(best, (-hy - oy) / dy)
        for obj in self.circles():
            if not ball and obj.kind == "ball":
                continue
            fx, fy = obj.x - ox, obj.y - oy
            along = fx * dx + fy * dy
            if along <= 0:
                continue
            across2 = fx * fx + fy * fy - along * along
            r2 = obj.radius * obj.radius
            if across2 > r2:
                continue
            hit = along - math.sqrt(r2 - across2)
            if 0 < hit < best:
                best = hit
        return best
