"""Each ROS 2 observer kind on live ROS-2-shaped publishers, services and nodes."""

from __future__ import annotations

import time
from typing import Any, Iterator

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mbd.errors import ModelError
from mbd.models.model import Component, Connection, Model
from mbd.observers.observer import Observer
from mbd.observers.ros2.observers import (
    FieldObserver,
    LatencyObserver,
    LossObserver,
    NodeObserver,
    PublisherObserver,
    ServiceObserver,
    TopicObserver,
    field_path,
)
from mbd.observers.ros2.participant import Participant
from mbd.observers.ros2.session import open_ros2_session
from mbd.observers.ros2.wire import Attachment, message
from tests.observers.observer_helpers import declaration
from tests.observers.ros2.ros2_helpers import Robot, wait_for

LASER = "sensor_msgs/msg/LaserScan"


def model() -> Model:
    return Model(
        name="ros2",
        source="ros2.xml",
        components={
            "laser": Component("laser", attributes={"ros-node": "/laser"}),
            "base": Component("base", attributes={"ros-node": "/robot1/base"}),
        },
        connections={
            "scan": Connection("scan", attributes={"ros-topic": "/scan", "ros-type": LASER}),
            "cmd_vel": Connection(
                "cmd_vel", attributes={"ros-topic": "/cmd_vel", "ros-type": "geometry_msgs/msg/Twist"}
            ),
            "count": Connection(
                "count", attributes={"ros-service": "/laser/get_count", "ros-type": "std_srvs/srv/Trigger"}
            ),
        },
    )


@pytest.fixture
def session(robot: Robot) -> Iterator[Any]:
    opened = open_ros2_session([robot.endpoint])
    yield opened
    opened.close()


def watch(observer: Observer, session: Any) -> Observer:
    observer.setup(session, time.monotonic)
    return observer


def value_of(observer: Observer, want: bool | None, timeout: float = 10.0) -> bool:
    return bool(wait_for(lambda: observer.evaluate(time.monotonic())[observer.atoms[0]] is want or None, timeout))


def scan(first: float) -> Any:
    ranges = np.full(4, 3.0, dtype=np.float32)
    ranges[0] = first
    return message(LASER, ranges=ranges)


def test_the_keys_come_from_the_model_for_the_domain_in_force(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", "5")
    topic = TopicObserver(declaration("ros2-topic", connection="scan", **{"period-ms": "200"}), model())
    assert topic.key.startswith("5/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_")
    assert topic.atoms == ("correct(scan)",)
    explicit = TopicObserver(
        declaration(
            "ros2-topic", connection="scan", topic="/robot1/scan", type=LASER, domain="2", **{"period-ms": "200"}
        ),
        model(),
    )
    assert explicit.key.startswith("2/robot1/scan/")
    node = NodeObserver(declaration("ros2-node", component="base"), model())
    assert node.token == "@ros2_lv/5/*/*/*/NN/*/%robot1/base" and node.atoms == ("correct_processes(base)",)


@pytest.mark.parametrize(
    "attributes, why",
    [
        ({"connection": "cmd_vel", "topic": "/cmd_vel", "type": "Twist", "period-ms": "100"}, "not a ROS 2 type"),
        (
            {"connection": "cmd_vel", "topic": "chatter", "type": "std_msgs/msg/String", "period-ms": "100"},
            "not a fully qualified",
        ),
        ({"connection": "cmd_vel", "period-ms": "100"}, "no ROS 2 topic"),
        ({"connection": "cmd_vel", "topic": "/x", "type": "std_msgs/msg/Nope", "period-ms": "100"}, "type store"),
        ({"connection": "scan", "domain": "300", "period-ms": "100"}, "not a ROS 2 domain"),
    ],
)
def test_a_bad_ros2_declaration_is_one_line_at_its_line(attributes: dict[str, str], why: str) -> None:
    bare = Model(
        name="m", source="m.xml", connections={"cmd_vel": Connection("cmd_vel"), "scan": model().connections["scan"]}
    )
    with pytest.raises(ModelError, match=why) as raised:
        TopicObserver(declaration("ros2-topic", **attributes), bare)
    assert ":7:" in str(raised.value) and "\n" not in str(raised.value)


def test_a_field_path_reads_indices_and_nested_fields() -> None:
    assert field_path("ranges[0]") == ("ranges", 0)
    assert field_path("twist.linear.x") == ("twist", "linear", "x")
    assert field_path("a[1][2].b") == ("a", 1, 2, "b")
    for bad in ("", "ranges[", "a..b", "1x"):
        with pytest.raises(ValueError):
            field_path(bad)


@pytest.mark.live
def test_topic_rate_node_and_publisher_presence_follow_a_live_node(robot: Robot, session: Any) -> None:
    node_session = open_ros2_session([robot.endpoint])
    try:
        topic = watch(
            TopicObserver(
                declaration("ros2-topic", connection="scan", **{"period-ms": "300", "grace-ms": "0"}), model()
            ),
            session,
        )
        node = watch(NodeObserver(declaration("ros2-node", component="laser", **{"grace-ms": "0"}), model()), session)
        publisher = watch(
            PublisherObserver(declaration("ros2-publisher", connection="scan", **{"grace-ms": "0"}), model()), session
        )
        assert value_of(node, False) and value_of(publisher, False)
        laser = Participant(node_session, "/laser")
        pub = laser.publisher("/scan", LASER)
        assert value_of(node, True) and value_of(publisher, True)
        for _ in range(5):
            pub.publish(scan(1.0))
            time.sleep(0.05)
        assert value_of(topic, True, 3)
        assert value_of(topic, False, 3)  # nothing for a period
        pub.close()
        assert value_of(publisher, False) and value_of(node, True)
        laser.close()
        assert value_of(node, False)
    finally:
        node_session.close()


@pytest.mark.live
def test_loss_and_latency_come_from_the_attachment(robot: Robot, session: Any) -> None:
    loss = watch(
        LossObserver(
            declaration("ros2-loss", connection="scan", **{"max-loss": "0.2", "window-ms": "2000", "grace-ms": "0"}),
            model(),
        ),
        session,
    )
    latency = watch(
        LatencyObserver(
            declaration(
                "ros2-latency", connection="scan", **{"max-latency-ms": "500", "window-ms": "800", "grace-ms": "0"}
            ),
            model(),
        ),
        session,
    )
    node_session = open_ros2_session([robot.endpoint])
    try:
        pub = Participant(node_session, "/laser").publisher("/scan", LASER)
        time.sleep(0.5)
        for _ in range(10):
            pub.publish(scan(1.0))
            time.sleep(0.02)
        assert value_of(loss, True) and value_of(latency, True)
        for _ in range(10):  # every other message lost: the sequence jumps by two
            pub.sequence += 1
            pub.publish(scan(1.0))
            time.sleep(0.02)
        assert value_of(loss, False)
        time.sleep(0.9)
        for _ in range(5):  # stamped a second ago: late
            pub.publish(scan(1.0), stamp_ns=time.time_ns() - 1_000_000_000)
            time.sleep(0.02)
        assert value_of(latency, False)
        assert value_of(latency, None, 3)  # nothing in the window: unknown
    finally:
        node_session.close()


@pytest.mark.live
def test_a_decoded_field_against_a_threshold_with_hysteresis(robot: Robot, session: Any) -> None:
    near = watch(
        FieldObserver(
            declaration(
                "ros2-value",
                connection="scan",
                field="ranges[0]",
                atom="obs_obstacle(laser)",
                threshold="0.5",
                when="below",
                hysteresis="0.1",
                **{"grace-ms": "0"},
            ),
            model(),
        ),
        session,
    )
    moving = watch(
        FieldObserver(
            declaration(
                "ros2-value",
                connection="cmd_vel",
                field="linear.x",
                atom="obs_move(base)",
                threshold="0.05",
                when="above",
                **{"grace-ms": "0"},
            ),
            model(),
        ),
        session,
    )
    node_session = open_ros2_session([robot.endpoint])
    try:
        laser = Participant(node_session, "/laser")
        pub = laser.publisher("/scan", LASER)
        cmd = laser.publisher("/cmd_vel", "geometry_msgs/msg/Twist")
        time.sleep(0.5)

        def send(first: float) -> None:
            pub.publish(scan(first))
            time.sleep(0.05)

        send(2.0)
        assert value_of(near, False)
        send(0.45)  # below the threshold but within the hysteresis: still false
        near.evaluate(time.monotonic())
        assert near.values[near.atoms[0]] is False
        send(0.35)
        assert value_of(near, True)
        send(0.55)  # above the threshold, within the hysteresis: still true
        near.evaluate(time.monotonic())
        assert near.values[near.atoms[0]] is True
        send(0.65)
        assert value_of(near, False)
        cmd.publish(message("geometry_msgs/msg/Twist", linear=message("geometry_msgs/msg/Vector3", x=0.3)))
        assert value_of(moving, True)
        pub.publish(message(LASER))  # no ranges[0]: a problem, not a crash
        assert wait_for(lambda: near.evaluate(time.monotonic()) is not None and near.problems, 5)
        assert "no element [0]" in near.problems[0]
    finally:
        node_session.close()


@pytest.mark.live
def test_a_service_answering_and_not(robot: Robot, session: Any) -> None:
    calls = watch(
        ServiceObserver(
            declaration(
                "ros2-service", connection="count", **{"period-ms": "100", "timeout-ms": "300", "grace-ms": "0"}
            ),
            model(),
        ),
        session,
    )
    node_session = open_ros2_session([robot.endpoint])
    try:
        assert value_of(calls, False)
        laser = Participant(node_session, "/laser")
        laser.service(
            "/laser/get_count",
            "std_srvs/srv/Trigger",
            lambda request: message("std_srvs/srv/Trigger_Response", success=True, message="3"),
        )
        assert value_of(calls, True)
        laser.close()
        assert value_of(calls, False)
    finally:
        calls.shutdown()
        node_session.close()


@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 3)), min_size=1, max_size=60))
def test_loss_counts_the_gaps_of_each_publisher_as_a_brute_force_does(steps: list[tuple[int, int]]) -> None:
    """Random interleavings of three publishers, each skipping up to 3 numbers at a time."""
    observer = LossObserver(declaration("ros2-loss", connection="scan", **{"max-loss": "0.5"}), model())
    sequences = {g: 0 for g in range(3)}
    received: dict[int, list[int]] = {g: [] for g in range(3)}
    for at, (gid, skip) in enumerate(steps):
        sequences[gid] += 1 + skip
        received[gid].append(sequences[gid])
        attachment = Attachment(sequences[gid], 0, bytes([gid]) * 16)
        observer.on_event(float(at) / 1000, "sample", (0, attachment.encode()))
    lost = sum(m for _, m in observer.recent)
    # brute force: the numbers each publisher skipped after its first message
    expected = sum(len(set(range(seqs[0], seqs[-1] + 1)) - set(seqs)) for seqs in received.values() if seqs)
    assert lost == expected
