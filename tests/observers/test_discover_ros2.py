"""``mbd discover --ros2`` on a ROS-2-shaped robot (examples/ros2/nodes: a plain router and
talker, listener, laser and follower nodes on rmw_zenoh's wire), then ``mbd supervise`` of
the model it wrote: a killed node is diagnosed by name."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

from mbd.models.reader import load_model
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

from .ros2.ros2_helpers import Robot

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]


@pytest.fixture
def pipeline() -> Iterator[tuple[Robot, dict[str, subprocess.Popen[bytes]]]]:
    robot = Robot()
    try:
        nodes = {role: robot.node(role, "--name", f"/{role}") for role in ("talker", "listener", "laser", "follower")}
        yield robot, nodes
    finally:
        robot.close()


def test_discover_then_supervise_the_ros2_pipeline_and_a_killed_node_is_diagnosed(
    pipeline: tuple[Robot, dict[str, subprocess.Popen[bytes]]], tmp_path: Path
) -> None:
    robot, nodes = pipeline
    model_path = tmp_path / "robot.xml"
    time.sleep(1.0)
    found = subprocess.run(
        [
            *MBD,
            "discover",
            "--ros2",
            "--connect",
            robot.endpoint,  # --security none by default
            "--duration",
            "6",
            "-o",
            str(model_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert found.returncode == 0, found.stderr
    checked = subprocess.run([*MBD, "validate", str(model_path)], capture_output=True, text=True, timeout=60)
    assert checked.returncode == 0, checked.stderr
    model = load_model(model_path)
    assert set(model.components) == {"talker", "listener", "laser", "follower"}
    assert sorted((d.component, d.on, d.strength) for d in model.dependencies) == [
        ("follower", "laser", "weak"),
        ("listener", "talker", "weak"),
    ]
    assert [(o.connection, o.inputs) for o in model.components["follower"].outputs] == [("cmd_vel", ("scan",))]
    kinds = sorted(
        (d.attributes["kind"], d.attributes.get("component") or d.attributes["connection"]) for d in model.observers
    )
    assert kinds == sorted(
        [
            ("ros2-topic", "chatter"),
            ("ros2-topic", "scan"),
            ("ros2-topic", "cmd_vel"),
            *[(k, n) for n in ("talker", "listener", "laser", "follower") for k in ("ros2-node", "processes")],
        ]
    )
    text = model_path.read_text()
    assert "GUESSED" in text
    assert '<component name="laser" ros-node="/laser" processes="1">' in text
    assert '<connection name="scan" ros-topic="/scan" ros-type="sensor_msgs/msg/LaserScan"/>' in text

    out = tmp_path / "supervise.out"
    with out.open("w") as sink:
        supervisor = popen_dying_with_parent(
            [
                *MBD,
                "supervise",
                str(model_path),
                "--connect",
                robot.endpoint,
                "--security",
                "none",
                "--launcher",
                "none",
                "--history",
                str(tmp_path / "history.json"),
                "--duration",
                "45",
            ],
            stdout=sink,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + 20
        while "started:" not in out.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(3.0)
        assert "diagnosis:" not in out.read_text(), out.read_text()
        robot.stop(nodes["laser"])
        deadline = time.monotonic() + 25
        while not re.search(r"diagnosis: \{laser\}", out.read_text()) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert re.search(r"diagnosis: \{laser\}", out.read_text()), out.read_text()
    finally:
        stop_process_group(supervisor, timeout=5)


def test_a_domain_without_nodes_is_one_line_and_exit_4(tmp_path: Path) -> None:
    robot = Robot()
    try:
        found = subprocess.run(
            [
                *MBD,
                "discover",
                "--ros2",
                "--domain",
                "7",
                "--connect",
                robot.endpoint,
                "--security",
                "none",
                "--duration",
                "1.5",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        robot.close()
    assert found.returncode == 4, found
    assert len(found.stderr.splitlines()) == 1 and "no ROS 2 node in domain 7" in found.stderr


def test_a_plain_watch_of_a_ros2_system_says_to_give_ros2(
    pipeline: tuple[Robot, dict[str, subprocess.Popen[bytes]]],
) -> None:
    robot, _ = pipeline
    found = subprocess.run(
        [*MBD, "discover", "--connect", robot.endpoint, "--security", "none", "--duration", "3"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "give --ros2" in found.stderr


def test_nothing_listening_for_ros2_is_one_line_and_exit_4() -> None:
    from mbd.observers.session import free_endpoint

    endpoint = free_endpoint()
    found = subprocess.run(
        [*MBD, "discover", "--ros2", "--connect", endpoint, "--duration", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert found.returncode == 4, found
    assert len(found.stderr.splitlines()) == 1 and endpoint in found.stderr
