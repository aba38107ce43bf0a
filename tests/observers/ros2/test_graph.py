"""The ROS 2 graph read from the liveliness tokens of ROS-2-shaped node processes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mbd.observers.ros2.graph import Ros2Graph, read_graph
from mbd.observers.ros2.session import open_ros2_session
from tests.observers.ros2.ros2_helpers import Robot, wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

STRING = "std_msgs/msg/String"


def _mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=60)


def test_the_graph_lists_nodes_with_their_topics_and_services(robot: Robot) -> None:
    robot.node("talker")
    robot.node("listener", "--name", "/robot1/listener")
    robot.node("laser", "--lifecycle")
    session = open_ros2_session([robot.endpoint])
    try:
        graph = wait_for(lambda: (g := read_graph(session, 0)) and len(g.nodes) == 3 and g)
        assert graph, "the three nodes did not appear"
        assert [n.name for n in graph.nodes] == ["/laser", "/robot1/listener", "/talker"]
        talker = graph.node("/talker")
        assert talker is not None and talker.announced
        assert [(p.name, p.type) for p in talker.publishers] == [("/chatter", STRING)]
        assert talker.publishers[0].key.startswith("0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c74")
        listener = graph.node("/robot1/listener")
        assert listener is not None and listener.namespace == "/robot1"
        assert [(s.name, s.type) for s in listener.subscriptions] == [("/chatter", STRING)]
        assert [(s.name, s.type) for s in listener.services] == [("/robot1/listener/get_count", "std_srvs/srv/Trigger")]
        laser = graph.node("/laser")
        assert laser is not None
        assert {s.name for s in laser.services} == {"/laser/get_state", "/laser/change_state"}
        assert graph.topics() == {"/chatter": (STRING,), "/scan": ("sensor_msgs/msg/LaserScan",)}
        assert graph.publishers_of("/chatter") == ("/talker",) and graph.subscribers_of("/chatter") == (
            "/robot1/listener",
        )
        assert read_graph(session, 1).nodes == ()  # another domain sees nothing
    finally:
        session.close()


def test_the_followed_graph_sees_a_node_appear_and_go(robot: Robot) -> None:
    session = open_ros2_session([robot.endpoint])
    changes: list[tuple[bool, str]] = []
    graph = Ros2Graph(session, 0, on_change=lambda appeared, token: changes.append((appeared, token.kind)))
    try:
        assert graph.start(0.5).nodes == ()
        talker = robot.node("talker")
        assert graph.wait_until(lambda g: g.node("/talker") is not None and bool(g.node("/talker").publishers), 10)  # type: ignore[union-attr]
        robot.stop(talker)
        assert graph.wait_until(lambda g: not g.nodes, 10) is not None
        assert (True, "NN") in changes and (True, "MP") in changes and (False, "NN") in changes
    finally:
        graph.close()
        session.close()


def test_mbd_ros2_graph_prints_the_graph_as_text_and_json(robot: Robot) -> None:
    robot.node("talker")
    robot.node("listener")
    session = open_ros2_session([robot.endpoint])
    try:
        assert wait_for(lambda: len(read_graph(session, 0).nodes) == 2)
    finally:
        session.close()
    text = _mbd("ros2", "graph", "--connect", robot.endpoint)
    assert text.returncode == 0, text.stderr
    assert "/talker\n  publishes  /chatter  [std_msgs/msg/String]" in text.stdout
    assert "/listener\n  subscribes /chatter  [std_msgs/msg/String]" in text.stdout
    as_json = _mbd("ros2", "graph", "--connect", robot.endpoint, "--format", "json")
    assert as_json.returncode == 0, as_json.stderr
    data = json.loads(as_json.stdout)
    assert data["topics"] == {"/chatter": ["std_msgs/msg/String"]}
    assert sorted(n["name"] for n in data["nodes"]) == ["/listener", "/talker"]


def test_mbd_ros2_graph_exits_4_with_one_line_when_nothing_answers(robot: Robot) -> None:
    from mbd.observers.session import free_endpoint

    nobody = _mbd("ros2", "graph", "--connect", free_endpoint())
    assert nobody.returncode == 4 and nobody.stdout == ""
    assert len(nobody.stderr.strip().splitlines()) == 1 and "nothing listening" in nobody.stderr
    empty = _mbd("ros2", "graph", "--connect", robot.endpoint, "--domain", "7")
    assert empty.returncode == 4 and len(empty.stderr.strip().splitlines()) == 1
    assert "no ROS 2 node answered on @ros2_lv/7/**" in empty.stderr
    bad = _mbd("ros2", "graph", "--connect", "nonsense")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
