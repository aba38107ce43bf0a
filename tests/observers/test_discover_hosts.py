"""Which process on this host is a discovered component: only when exactly one fits."""

from __future__ import annotations

import re

from mbd.observers.discover.hosts import HostProcess, host_processes, identify
from mbd.observers.discover.system import Participant

SENSOR = HostProcess(10, ("python3", "/opt/demo/node.py", "--name", "sensor", "--token", "demo/alive/sensor"), "/opt")
TALKER = HostProcess(11, ("/opt/ros/lib/demo/talker", "--ros-args", "-r", "__node:=talker"), "/")
TALKER_NS = HostProcess(12, ("/opt/ros/lib/demo/talker", "--ros-args", "-r", "__node:=talker", "-r", "__ns:=/r1"))
OTHER = HostProcess(13, ("bash", "-c", "echo sensor"))
SCRIPT = HostProcess(14, ("sh", "./logger.sh"))


def test_a_ros_node_is_the_process_remapped_to_its_name_and_namespace() -> None:
    root = identify(Participant("/talker", ros_node="/talker"), "talker", [TALKER, TALKER_NS, OTHER])
    assert root.process == TALKER
    ns = identify(Participant("/r1/talker", ros_node="/r1/talker"), "r1.talker", [TALKER, TALKER_NS])
    assert ns.process == TALKER_NS


def test_a_plain_component_is_found_by_its_token_name_option_or_script() -> None:
    assert identify(Participant("sensor", token="demo/alive/sensor"), "sensor", [SENSOR, OTHER]).process == SENSOR
    assert identify(Participant("logger"), "logger", [SENSOR, SCRIPT]).process == SCRIPT
    assert identify(Participant("echo"), "echo", [OTHER]).process is None  # an argument, not an option value


def test_two_fitting_processes_identify_none_and_are_counted() -> None:
    twin = HostProcess(20, SENSOR.argv)
    found = identify(Participant("sensor", token="demo/alive/sensor"), "sensor", [SENSOR, twin])
    assert found.process is None and found.matches == 2 and found.pattern is None


def test_the_pattern_finds_the_process_by_its_whole_command_line() -> None:
    found = identify(Participant("sensor", token="demo/alive/sensor"), "sensor", [SENSOR])
    assert found.pattern is not None and found.command is not None
    assert re.search(found.pattern, " ".join(SENSOR.argv))
    assert not re.search(found.pattern, " ".join((*SENSOR.argv[:-1], "demo/alive/other")))


def test_this_host_lists_live_processes_but_not_this_one() -> None:
    import os

    listed = host_processes()
    assert listed and all(p.pid != os.getpid() for p in listed)
    assert os.getppid() in {p.pid for p in listed}


def test_of_two_copies_the_one_that_names_the_watched_endpoint_is_identified() -> None:
    here = HostProcess(30, ("python3", "node.py", "--connect", "tcp/127.0.0.1:7001", "--name", "sensor"))
    there = HostProcess(31, ("python3", "node.py", "--connect", "tcp/127.0.0.1:7002", "--name", "sensor"))
    found = identify(Participant("sensor"), "sensor", [here, there], "tcp/127.0.0.1:7002")
    assert found.process == there
    assert identify(Participant("sensor"), "sensor", [here, there], "tcp/127.0.0.1:7003").process is None


def test_a_ros_node_without_remapping_is_its_binary_or_its_full_name_as_an_option_value() -> None:
    binary = HostProcess(40, ("/opt/ros/jazzy/lib/demo_nodes_cpp/listener",))
    wrapper = HostProcess(41, ("/usr/bin/python3", "/opt/ros/jazzy/bin/ros2", "run", "demo_nodes_cpp", "listener"))
    named = HostProcess(42, ("python3", "ros2_node.py", "laser", "--name", "/r1/laser"))
    remapped = HostProcess(43, ("/opt/ros/jazzy/lib/demo_nodes_cpp/listener", "--ros-args", "-r", "__node:=other"))
    assert (
        identify(Participant("/listener", ros_node="/listener"), "listener", [binary, wrapper, remapped]).process
        == binary
    )
    assert identify(Participant("/r1/laser", ros_node="/r1/laser"), "r1.laser", [named, binary]).process == named
    assert identify(Participant("/laser", ros_node="/laser"), "laser", [named]).process is None
