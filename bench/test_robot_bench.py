"""Cost of the simulator's work per step, pure Python (robot/sim): what keeps the stack light.

Baseline in the same run: the drive physics alone (``World.step``); against it the
laser scan (361 ray casts), the camera frame, the sonar ring and the CAN frames
of the controllers.  Run: ``pytest bench/test_robot_bench.py``.
"""

from __future__ import annotations

import random

from mbd.robot.kinematics import wheel_speeds
from mbd.robot.sim.controllers import DriveController, KickerController, SonarController
from mbd.robot.sim.sensors import Camera, Laser, SonarRing
from mbd.robot.sim.world import World


def _world() -> World:
    world = World()
    world.command_wheels(wheel_speeds(0.4, 0.0, 0.2))
    return world


def test_bench_drive_physics_step_baseline(benchmark) -> None:  # type: ignore[no-untyped-def]
    world = _world()
    benchmark(world.step, 0.05)


def test_bench_laser_scan_of_361_beams(benchmark) -> None:  # type: ignore[no-untyped-def]
    world = _world()
    laser = Laser(random.Random(1))
    scan = benchmark(laser.scan, world)
    assert len(scan["ranges"]) == 361


def test_bench_camera_frame(benchmark) -> None:  # type: ignore[no-untyped-def]
    world = _world()
    camera = Camera(random.Random(1))
    benchmark(camera.frame, world)


def test_bench_sensor_step_of_the_simulator(benchmark) -> None:  # type: ignore[no-untyped-def]
    """One 10 Hz sensor step: physics, controllers' frames, sonar, camera and laser."""
    world = _world()
    rng = random.Random(1)
    drive, sonar, kicker = DriveController(world), SonarController(world, SonarRing(rng)), KickerController()
    camera, laser = Camera(rng), Laser(rng)

    def step() -> None:
        world.step(0.05)
        drive.frames(0.05)
        sonar.frames()
        kicker.frames()
        camera.frame(world)
        laser.scan(world)

    benchmark(step)
