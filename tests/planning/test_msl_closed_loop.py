"""The soccer robot's Π in a closed loop with the simulator's world, without processes.

The world (:class:`mbd.robot.sim.world.World`), its kicker model and BE's motion law
(:func:`mbd.robot.services.be.move_to`) stand in for the stack; the grounding, Π and
the executor are the ones the PL service runs.
"""

from __future__ import annotations

import math
import random

from mbd.robot.keys import CAN_KICK
from mbd.robot.kinematics import wheel_speeds
from mbd.robot.planning.executor import Agent, Outcome
from mbd.robot.planning.msl import OPPONENT_GOAL, SPECS, MslGrounding, behaviour_for, knowledge_base, msl_task
from mbd.robot.services.be import move_to
from mbd.robot.services.pl import BehaviourActuator
from mbd.robot.sim.controllers import KickerController
from mbd.robot.sim.world import World

DT = 0.05


class Loop:
    def __init__(self, seed: int = 3, start: tuple[float, float, float] = (-2.0, 0.0, 0.0)) -> None:
        self.world = World()
        self.world.pose.x, self.world.pose.y, self.world.pose.theta = start
        self.kicker = KickerController(self.world)
        self.rng = random.Random(seed)
        self.grounding = MslGrounding()
        self.actuator = BehaviourActuator()
        self.now = 0.0
        self.agent = Agent(msl_task(), knowledge_base(), SPECS, self.actuator, self.grounding, lambda: self.now)
        self.kicked_serial: object = None
        self.camera_range = 7.0

    def world_state(self) -> dict[str, object]:
        pose = self.world.pose
        ball = self.world.ball
        distance = math.hypot(ball.x - pose.x, ball.y - pose.y)
        seen = None
        if distance <= self.camera_range:
            seen = [ball.x + self.rng.gauss(0, 0.01 * distance), ball.y + self.rng.gauss(0, 0.01 * distance)]
        return {"pose": [pose.x, pose.y, pose.theta], "ball": seen}

    def run(self, seconds: float, until=None) -> None:
        steps = int(seconds / DT)
        for k in range(steps):
            self.now += DT
            if k % 2 == 0:  # PL and BE at 10 Hz
                state = self.world_state()
                self.grounding.note_state(state, self.now)
                self.agent.tick()
                request = behaviour_for(self.actuator.action, state, self.actuator.serial)
                vx = vy = omega = 0.0
                if request["action"] == "move":
                    vx, vy, omega, _ = move_to(state["pose"], request["x"], request["y"], request.get("heading"))  # type: ignore[arg-type]
                elif request["action"] == "kick" and request["serial"] != self.kicked_serial:
                    self.kicked_serial = request["serial"]
                    self.kicker.receive((CAN_KICK, bytes([request["power"]])))
                self.world.command_wheels(wheel_speeds(vx, vy, omega))
            self.world.step(DT)
            self.kicker.step(DT)
            if until is not None and until(self):
                return


def _goal_distance(world: World) -> float:
    return math.hypot(OPPONENT_GOAL[0] - world.ball.x, OPPONENT_GOAL[1] - world.ball.y)


def test_the_robot_gets_the_ball_and_kicks_it_towards_the_goal() -> None:
    loop = Loop()
    before = _goal_distance(loop.world)
    loop.run(40.0, until=lambda lp: lp.kicker.hits >= 1)
    assert loop.kicker.hits >= 1
    problems = [r.problem for r in loop.agent.history]
    assert "get" in problems and "kick" in problems
    loop.run(1.0)
    assert _goal_distance(loop.world) < before - 1.0  # rolled a metre and more towards the goal
    kicks = [r for r in loop.agent.records() if r.problem == "kick"]
    assert kicks and kicks[-1].outcome is Outcome.SUCCEEDED


def test_the_robot_searches_when_the_ball_is_out_of_sight_then_gets_it() -> None:
    loop = Loop(start=(-5.0, -3.0, 0.0))
    loop.camera_range = 4.0  # short sight: the ball (0, 2.5) is 7.4 m away at the start
    loop.run(60.0, until=lambda lp: lp.kicker.hits >= 1)
    problems = [r.problem for r in loop.agent.history]
    assert problems[0] == "find"
    assert "get" in problems and loop.kicker.hits >= 1


def test_a_blocked_finding_aborts_the_plan_and_the_robot_backs_off_to_patrol() -> None:
    loop = Loop()
    loop.run(1.0)
    assert loop.agent.current_problem is not None and loop.agent.current_problem.name == "get"
    loop.grounding.note_finding([["env"]], loop.now)
    loop.run(0.2)
    ended = loop.agent.records()
    assert ended[-1].problem == "get" and ended[-1].outcome is Outcome.ABORTED
    assert "invariant" in ended[-1].reason
    assert loop.agent.current_problem is not None and loop.agent.current_problem.name.startswith("patrol")
    loop.run(10.0)  # the finding passes: the robot goes for the ball again
    assert loop.agent.current_problem is not None and loop.agent.current_problem.name in ("get", "kick")


def test_a_finding_that_does_not_name_the_environment_changes_nothing() -> None:
    grounding = MslGrounding()
    assert grounding.note_finding([["MO"]], 0.0) is False
    assert grounding.observe(0.0)["blocked(env)"] is False
    assert grounding.note_finding([["env"], ["m"]], 0.0) is True
    assert grounding.observe(1.0)["blocked(env)"] is True


def _min_front(world: World) -> float:
    angles = [world.pose.theta + math.radians(a) for a in range(-30, 31, 2)]
    return min(world.raycast(a, 8.0, ball=False) for a in angles)


def test_the_robot_never_moves_with_an_obstacle_in_the_lasers_reach() -> None:
    # "movement implies not obstacle" (seed Section 7.3) must hold while the robot plays,
    # or the supervisor would find the environment abnormal.
    for start in ((-2.0, 0.0, 0.0), (4.5, -1.0, 3.0), (-5.0, 3.0, -0.5)):
        loop = Loop(start=start)
        closest = math.inf
        for _ in range(300):  # 60 s
            loop.run(0.2)
            moving = math.hypot(*loop.world.motion[:2]) > 0.05
            if moving:
                closest = min(closest, _min_front(loop.world))
        assert closest > 0.5, (start, closest)
        assert loop.kicker.hits >= 1, start


def test_a_path_through_an_obstacle_goes_round_it() -> None:
    from mbd.robot.field import OBSTACLES
    from mbd.robot.planning.msl import OBSTACLE_CLEARANCE, safe_waypoint

    ox, oy = OBSTACLES[0]
    via = safe_waypoint((ox - 3.0, oy), (ox + 3.0, oy))
    assert math.hypot(via[0] - ox, via[1] - oy) > OBSTACLE_CLEARANCE
    assert safe_waypoint((ox - 3.0, oy + 2.0), (ox + 3.0, oy + 2.0)) == (ox + 3.0, oy + 2.0)
    out = safe_waypoint((ox + 0.5, oy), (ox - 3.0, oy))
    assert math.hypot(out[0] - ox, out[1] - oy) > OBSTACLE_CLEARANCE and out[0] > ox
