"""Unit tests of the stack's pure parts: kinematics, the socketcand server with python-can, predictions."""

from __future__ import annotations

import math
import threading
import time

import can
import pytest

from mbd.models.dependencies import start_order, start_waves
from mbd.models.reader import load_model
from mbd.robot.kinematics import body_velocity, wheel_speeds
from mbd.robot.launcher.stack import DEFAULT_MODEL
from mbd.robot.predictions import predicted_observations, stopped_connections
from mbd.robot.services.can import collect_frames
from mbd.robot.sim.socketcand import SocketcandServer, format_frame, parse_send
from mbd.robot.sim.world import World


def test_wheel_speeds_and_body_velocity_are_inverse() -> None:
    for velocity in [(0.5, 0.0, 0.0), (0.0, -0.3, 0.0), (0.2, 0.1, 0.7), (0.0, 0.0, -1.0)]:
        back = body_velocity(wheel_speeds(*velocity))
        assert all(math.isclose(a, b, abs_tol=1e-9) for a, b in zip(back, velocity))


def test_blocked_robot_turns_its_wheels_but_does_not_move() -> None:
    world = World()
    world.set_blocked(True)
    start = (world.pose.x, world.pose.y)
    for _ in range(20):
        world.command_wheels(wheel_speeds(0.5, 0.0, 0.0))
        world.step(0.05)
    assert max(abs(w) for w in world.wheel_speeds) > 0.3
    assert (world.pose.x, world.pose.y) == start
    assert world.raycast(world.pose.theta, 8.0) < 0.5


def test_socketcand_frames_format_as_python_can_parses_them() -> None:
    from can.interfaces.socketcand.socketcand import convert_ascii_message_to_can_message

    message = convert_ascii_message_to_can_message(format_frame((0x180, bytes([1, 2, 255])), 12.5))
    assert message.arbitration_id == 0x180 and bytes(message.data) == bytes([1, 2, 255])
    assert not message.is_extended_id
    assert parse_send("< send 100 3 1 a ff >") == (0x100, bytes([1, 10, 255]))


@pytest.mark.live
def test_python_can_socketcand_bus_talks_to_the_simulated_bus() -> None:
    received: list[tuple[int, bytes]] = []
    server = SocketcandServer(0, "vcan0", received.append)
    server.start()
    bus = can.Bus(interface="socketcand", host="127.0.0.1", port=server.port, channel="vcan0")
    try:
        bus.send(can.Message(arbitration_id=0x100, data=bytes([1, 2, 3, 4]), is_extended_id=False))
        deadline = time.monotonic() + 5
        got = None
        while got is None and time.monotonic() < deadline:
            server.broadcast([(0x180, bytes([9, 8]))])
            got = bus.recv(timeout=0.2)
        assert got is not None and got.arbitration_id == 0x180 and bytes(got.data) == bytes([9, 8])
        while not received and time.monotonic() < deadline:
            time.sleep(0.01)
        assert received == [(0x100, bytes([1, 2, 3, 4]))]
    finally:
        bus.shutdown()
        server.close()


def test_the_can_bridge_takes_a_frame_that_comes_just_after_its_cycle_began() -> None:
    # The controller and the bridge both run at 20 Hz: a frame a few ms late must
    # still make this cycle's CAN_1, or the event runs at half its rate.
    sender = can.Bus(interface="virtual", channel="bridge-phase", receive_own_messages=False)
    bridge = can.Bus(interface="virtual", channel="bridge-phase", receive_own_messages=False)
    try:
        late = threading.Timer(
            0.01, lambda: [sender.send(can.Message(arbitration_id=0x100 + k, data=[k])) for k in range(3)]
        )
        late.start()
        frames = collect_frames(bridge, wait=0.5)
        late.join()
        time.sleep(0.02)
        frames += collect_frames(bridge, wait=0.0)
        assert frames == [[0x100, "00"], [0x101, "01"], [0x102, "02"]]
        began = time.monotonic()
        assert collect_frames(bridge, wait=0.05) == []
        assert time.monotonic() - began >= 0.04  # nothing came: it waited, it did not spin
    finally:
        sender.shutdown()
        bridge.shutdown()


def test_model_predicts_a_can_deadlock_stops_motion_sonar_kicker_and_what_follows() -> None:
    model = load_model(DEFAULT_MODEL)
    assert stopped_connections(model, "CAN") == {
        "CAN_1",
        "MotionDelta",
        "MotorSpeeds",
        "SonarScan",
        "KickerStatus",
        "WorldState",
        "DriveCommand",
        "Action",
    }
    spawned = predicted_observations(model, "spawn", "WM")
    assert [atom for atom, value in spawned.items() if not value] == ["correct_processes(WM)"]


def test_start_order_starts_each_service_after_what_it_depends_on() -> None:
    model = load_model(DEFAULT_MODEL)
    order = start_order(model, list(c.name for c in model.components.values() if c.type is None))
    for dep in model.dependencies:
        assert order.index(dep.on) < order.index(dep.component)


def test_start_waves_start_a_component_only_after_the_waves_it_depends_on() -> None:
    model = load_model(DEFAULT_MODEL)
    order = start_order(model, [c.name for c in model.components.values() if c.type is None])
    waves = start_waves(model, order)
    assert sorted(c for wave in waves for c in wave) == sorted(order)
    wave_of = {c: i for i, wave in enumerate(waves) for c in wave}
    for dep in model.dependencies:
        assert wave_of[dep.on] < wave_of[dep.component]
    assert waves[0] == ["CAN", "LASER", "ME", "OT"]


def test_the_models_connection_keys_are_the_keys_the_services_use() -> None:
    from mbd.robot.keys import CALL_KEYS, EVENT_KEYS

    model = load_model(DEFAULT_MODEL)
    for name, connection in model.connections.items():
        keys = EVENT_KEYS if connection.kind == "event" else CALL_KEYS
        assert keys[name] == connection.key, name


def test_a_service_run_with_python_m_spawns_helpers_of_its_own_module(monkeypatch) -> None:
    import importlib.util
    import sys
    import types

    from mbd.robot.services.ki import KickerService

    imported = object.__new__(KickerService)
    assert imported.module == "mbd.robot.services.ki"
    # under ``python -m mbd.robot.services.ki`` the class lives in ``__main__``, whose spec names the module
    main = types.ModuleType("__main__")
    main.__spec__ = importlib.util.find_spec("mbd.robot.services.ki")
    monkeypatch.setitem(sys.modules, "__main__", main)
    as_main = type("KickerService", (KickerService,), {"__module__": "__main__"})
    assert object.__new__(as_main).module == "mbd.robot.services.ki"
