"""A tiny delivery world for executor tests: rooms, doors, a letter, a robot that moves in steps."""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.resources import files
from typing import Mapping

from mbd.robot.planning.executor import ActionKind, ActionSpec
from mbd.robot.planning.reader import load_task
from mbd.robot.planning.strips import GroundAction, Task

EXAMPLES = files("mbd.robot.planning") / "examples"
DOMAIN = str(EXAMPLES / "delivery-domain.pddl")
PROBLEM = str(EXAMPLES / "delivery-problem.pddl")
INVARIANT = "accessible(room_d) and (accessible(room_a) or hold(letter))"
SPECS = {
    "move": ActionSpec(ActionKind.DURATIVE),
    "pickup": ActionSpec(ActionKind.DISCRETE, 1.0),
    "release": ActionSpec(ActionKind.DISCRETE, 1.0),
}
ROOMS = ("room_a", "room_c", "room_d")


def delivery_task() -> Task:
    return load_task(DOMAIN, PROBLEM)


@dataclass
class DeliveryWorld:
    """The environment: where the robot and the letter are, which doors are open.

    A move takes ``move_ticks`` steps of the actuator; pickup and release act at
    their start.  The world is also the observation source: it reports every atom.
    """

    robot: str = "room_c"
    letter: str | None = "room_a"  # None: the robot holds it
    open_doors: set[str] = field(default_factory=lambda: set(ROOMS))
    move_ticks: int = 3
    started: list[str] = field(default_factory=list)
    halts: int = 0
    _moving: tuple[str, int] | None = None

    # -- Actuator ----------------------------------------------------------------
    def start(self, action: GroundAction, now: float) -> None:
        self.started.append(action.name)
        if action.schema == "move":
            self._moving = (action.args[1], 0)
        elif action.schema == "pickup" and self.letter == self.robot:
            self.letter = None
        elif action.schema == "release" and self.letter is None:
            self.letter = self.robot

    def step(self, action: GroundAction, now: float) -> bool:
        if self._moving is not None:
            dest, done = self._moving
            if dest not in self.open_doors:
                return True  # the robot waits at the closed door
            done += 1
            if done >= self.move_ticks:
                self.robot = dest
                self._moving = None
            else:
                self._moving = (dest, done)
        return True

    def halt(self, now: float) -> None:
        self.halts += 1
        self._moving = None

    # -- ObservationSource ----------------------------------------------------------
    def observe(self, now: float) -> Mapping[str, bool]:
        obs: dict[str, bool] = {}
        for room in ROOMS:
            obs[f"at({room})"] = self.robot == room
            obs[f"accessible({room})"] = room in self.open_doors
            obs[f"isat(letter,{room})"] = self.letter == room
        obs["hold(letter)"] = self.letter is None
        return obs


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now

    def advance(self, dt: float = 0.5) -> float:
        self.now += dt
        return self.now
