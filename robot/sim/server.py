"""The simulator process: world, sensors and CAN controllers in one fixed-step loop.

Run as ``python -m mbd.robot.sim``.  It serves the CAN bus in the socketcand
protocol on ``$MBD_ROBOT_CAN_HOST:$MBD_ROBOT_CAN_PORT`` (a loopback address:
socketcand has no authentication), publishes the camera's and the
laser's raw data on the hardware links :data:`~mbd.robot.keys.SIM_CAMERA` and
:data:`~mbd.robot.keys.SIM_LASER` (and the ground truth on ``sim/truth``, for tests),
and takes hardware and environment faults on ``robot/sim/@fault`` (through
:mod:`mbd.rpc`, answered from the loop; at most :data:`FAULT_QUEUE` queued).
CAN frames from the bus wait for the loop in a queue of :data:`FRAME_QUEUE`; when a
stuck loop lets it fill, new frames are dropped, as a CAN controller drops frames
its receive buffer has no room for.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import signal
import sys
import threading
from typing import Any

import zenoh

from mbd.errors import UsageError
from mbd.robot.keys import CAN_CHANNEL, CAN_HOST_ENV, CAN_PORT_ENV, DEFAULT_CAN_PORT, SIM_CAMERA, SIM_LASER, fault_key
from mbd.robot.pacing import Pacer
from mbd.robot.sim.controllers import DriveController, Frame, KickerController, SonarController
from mbd.robot.sim.sensors import Camera, Laser, SonarRing
from mbd.robot.sim.socketcand import SocketcandServer
from mbd.robot.sim.world import World
from mbd.robot.transport import open_client
from mbd.rpc import BadRequest, RequestServer, get_bool, get_str
from mbd.security import is_loopback

__all__ = ["HARDWARE_FAULTS", "FAULT_QUEUE", "FRAME_QUEUE", "Simulator", "apply_fault", "main"]

RATE_HZ = 20.0
#: Fault requests queued for the simulator's loop before new ones are refused.
FAULT_QUEUE = 8
#: CAN frames queued for the simulator's loop before new ones are dropped.
FRAME_QUEUE = 2000
SENSOR_DIVIDER = 2  # camera, laser, sonar and kicker at 10 Hz

#: Hardware and environment fault kinds, with the model component they belong to.
HARDWARE_FAULTS = {
    "encoder-hang": "w",
    "dead-motor": "m",
    "blocked": "env",
    "carried": "env",
}


def _wheels(target: str, letter: str) -> set[int]:
    """``w`` means every wheel, ``w0``..``w3`` one of them."""
    if target in ("", letter):
        return {0, 1, 2, 3}
    if len(target) == 2 and target[0] == letter and target[1] in "0123":
        return {int(target[1])}
    raise ValueError(f"target {target!r} is not {letter} or {letter}0..{letter}3")


def apply_fault(world: World, kind: str, target: str, on: bool) -> dict[str, object]:
    """Switch one fault of the world on or off; returns the faults now active."""
    if kind == "encoder-hang":
        wheels = _wheels(target, "w")
        world.faults.encoder_hang = world.faults.encoder_hang | wheels if on else world.faults.encoder_hang - wheels
    elif kind == "dead-motor":
        wheels = _wheels(target, "m")
        world.faults.dead_motor = world.faults.dead_motor | wheels if on else world.faults.dead_motor - wheels
    elif kind == "blocked":
        world.set_blocked(on)
    elif kind == "carried":
        world.faults.carried = on
    elif kind == "clear":
        world.faults.encoder_hang.clear()
        world.faults.dead_motor.clear()
        world.set_blocked(False)
        world.faults.carried = False
    else:
        raise ValueError(f"unknown hardware fault {kind!r} (known: {', '.join(sorted(HARDWARE_FAULTS))}, clear)")
    return world.faults.describe()


class Simulator:
    """The world, its sensors and controllers, and the CAN server, stepped at :data:`RATE_HZ`."""

    def __init__(self, session: zenoh.Session, can_port: int, seed: int = 7, can_host: str = "127.0.0.1") -> None:
        if not is_loopback(can_host):
            raise UsageError(
                f"--can-host {can_host}: socketcand has no authentication, so it is served on loopback only"
            )
        rng = random.Random(seed)
        self.world = World()
        self.camera = Camera(rng)
        self.laser = Laser(rng)
        self.drive = DriveController(self.world)
        self.sonar = SonarController(self.world, SonarRing(rng))
        self.kicker = KickerController(self.world)
        self.session = session
        self._inbox: queue.Queue[Frame] = queue.Queue(maxsize=FRAME_QUEUE)
        self.dropped_frames = 0
        self.can = SocketcandServer(can_port, CAN_CHANNEL, self._receive, host=can_host)
        self._camera_pub = session.declare_publisher(SIM_CAMERA)
        self._laser_pub = session.declare_publisher(SIM_LASER)
        self._truth_pub = session.declare_publisher("sim/truth")
        self._faults = RequestServer(session, "sim-faults", capacity=FAULT_QUEUE, threaded=False)
        self._faults.route(fault_key("sim"), self._fault)
        self.stopping = threading.Event()

    def _receive(self, frame: Frame) -> None:
        try:
            self._inbox.put_nowait(frame)
        except queue.Full:
            self.dropped_frames += 1

    def run(self) -> None:
        self.can.start()
        dt = 1.0 / RATE_HZ
        tick = 0
        pacer = Pacer(RATE_HZ, self.stopping)
        while not self.stopping.is_set():
            self._faults.poll()
            while True:
                try:
                    frame = self._inbox.get_nowait()
                except queue.Empty:
                    break
                self.drive.receive(frame)
                self.kicker.receive(frame)
            self.world.step(dt)
            self.kicker.step(dt)
            frames = self.drive.frames(dt)
            if tick % SENSOR_DIVIDER == 0:
                frames += self.sonar.frames() + self.kicker.frames()
                self._camera_pub.put(json.dumps(self.camera.frame(self.world)))
                self._laser_pub.put(json.dumps(self.laser.scan(self.world)))
                self._truth_pub.put(json.dumps(self._truth()))
            self.can.broadcast(frames)
            tick += 1
            pacer.wait()
        self._faults.close()
        self.can.close()

    def _truth(self) -> dict[str, object]:
        pose = self.world.pose
        return {
            "t": round(self.world.time, 3),
            "pose": [round(pose.x, 3), round(pose.y, 3), round(pose.theta, 3)],
            "wheels": [round(w, 3) for w in self.world.wheel_speeds],
            "motion": [round(m, 3) for m in self.world.motion],
            "faults": self.world.faults.describe(),
            "kicks": self.kicker.kicks,
            "kick_hits": self.kicker.hits,
            "ball": [round(self.world.ball.x, 3), round(self.world.ball.y, 3)],
            "ball_velocity": [round(v, 3) for v in self.world.ball_velocity],
            "goals": self.world.goals,
        }

    def _fault(self, request: dict[str, Any]) -> dict[str, Any]:
        kind = get_str(request, "kind", "")
        target = get_str(request, "target", "")
        on = get_bool(request, "on", True)
        try:
            state = apply_fault(self.world, kind, target, on)
        except ValueError as error:
            raise BadRequest(str(error)) from None
        return {"ok": True, "faults": state}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mbd.robot.sim", description=__doc__.splitlines()[0])
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack's hub")
    parser.add_argument("--can-port", type=int, default=int(os.environ.get(CAN_PORT_ENV, DEFAULT_CAN_PORT)))
    parser.add_argument(
        "--can-host", default=os.environ.get(CAN_HOST_ENV, "127.0.0.1"), help="loopback address to serve socketcand on"
    )
    args = parser.parse_args(argv)
    session = open_client(args.endpoint, role="stack")
    try:
        sim = Simulator(session, args.can_port, can_host=args.can_host)
    except UsageError as error:
        session.close()
        print(f"python -m mbd.robot.sim: {error}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, lambda *_: sim.stopping.set())
    signal.signal(signal.SIGINT, lambda *_: sim.stopping.set())
    try:
        sim.run()
    finally:
        session.close()
    return 0
