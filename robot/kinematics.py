"""Kinematics of the four-wheel omnidirectional drive (seed Section 7.2).

The four omni-wheels sit at 45, 135, 225 and 315 degrees around the centre, at
distance :data:`WHEEL_RADIUS_FROM_CENTRE`, each rolling tangentially.  Wheel i
turns with ``v_i = -sin(a_i) vx + cos(a_i) vy + R omega``; the inverse is the
least-squares solution, exact for this symmetric layout.
"""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["WHEEL_ANGLES", "WHEEL_RADIUS_FROM_CENTRE", "TICKS_PER_METRE", "wheel_speeds", "body_velocity"]

WHEEL_ANGLES = tuple(math.radians(a) for a in (45.0, 135.0, 225.0, 315.0))
WHEEL_RADIUS_FROM_CENTRE = 0.2
#: Encoder resolution, ticks per metre of wheel travel.
TICKS_PER_METRE = 2000.0


def wheel_speeds(vx: float, vy: float, omega: float) -> list[float]:
    """Wheel surface speeds (m/s) for a body velocity (m/s, m/s, rad/s) in the robot frame."""
    r = WHEEL_RADIUS_FROM_CENTRE
    return [-math.sin(a) * vx + math.cos(a) * vy + r * omega for a in WHEEL_ANGLES]


def body_velocity(speeds: Sequence[float]) -> tuple[float, float, float]:
    """The body velocity (vx, vy, omega) that four wheel speeds produce."""
    vx = -0.5 * sum(math.sin(a) * s for a, s in zip(WHEEL_ANGLES, speeds))
    vy = 0.5 * sum(math.cos(a) * s for a, s in zip(WHEEL_ANGLES, speeds))
    omega = sum(speeds) / (4.0 * WHEEL_RADIUS_FROM_CENTRE)
    return vx, vy, omega
