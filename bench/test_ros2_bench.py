"""ROS 2 figures: reading a graph of 50 nodes and 200 topics; fault to healthy on the example robot.

Run: ``python -m pytest bench/test_ros2_bench.py -q -s -p no:cacheprovider``.  The load
average is printed beside each figure.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from mbd.observers.ros2.graph import Ros2Graph, read_graph
from mbd.observers.ros2.session import open_ros2_session
from mbd.supervision import EventKind, read_events
from tests.observers.ros2.ros2_helpers import REPO, Robot, wait_for
from tests.observers.ros2.test_ros2_robot_example import nodes_of


def _load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def test_bench_read_a_graph_of_50_nodes_and_200_topics(benchmark: Any, record_result: Any) -> None:
    robot = Robot()
    try:
        robot.node("bench", "--nodes", "50", "--topics", "4")
        session = open_ros2_session([robot.endpoint])
        try:
            assert wait_for(lambda: len(read_graph(session, 0).topics()) == 200, 60)

            def once() -> int:
                graph = Ros2Graph(session, 0)
                try:
                    return len(graph.start(2.0).nodes)
                finally:
                    graph.close()

            nodes = benchmark.pedantic(once, rounds=10, iterations=1)
            assert nodes == 50
            record_result("ros2 graph read (50 nodes, 200 topics, 250 subscriptions+)", "ours", benchmark)
            stats = benchmark.stats.stats
            print(
                f"\nros2 graph of 50 nodes / 200 topics: median {stats.median * 1000:.1f} ms,"
                f" max {stats.max * 1000:.1f} ms ({_load()})"
            )
            started = time.monotonic()
            full = read_graph(session, 0)
            print(
                f"read_graph (get, then quiet 0.2 s): {time.monotonic() - started:.3f} s,"
                f" {len(full.nodes)} nodes, {len(full.topics())} topics ({_load()})"
            )
        finally:
            session.close()
    finally:
        robot.close()


@pytest.mark.timeout(900)
def test_bench_fault_to_healthy_on_the_ros2_example(tmp_path: Path, benchmark: Any) -> None:
    robot = Robot()
    events = tmp_path / "events.jsonl"
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "MBD_ROS2_ROUTER": robot.endpoint,
        "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
    }
    supervisor = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            "examples/ros2/robot.xml",
            "--launch",
            "--connect",
            robot.endpoint,
            "--security",
            "none",
            "--events",
            str(events),
            "--history",
            str(tmp_path / "h.json"),
            "--duration",
            "800",
        ],
        cwd=REPO,
        env=env,
        text=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    figures: dict[str, list[float]] = {"killed": [], "hung": []}

    def recovered() -> int:
        return sum(1 for e in read_events(events) if e.KIND is EventKind.RECOVERED)

    def healthy_count() -> int:
        found = read_events(events)
        values: dict[str, Any] = {}
        for e in found:
            if e.KIND is EventKind.OBSERVATION:
                values[e.atom] = e.value  # type: ignore[attr-defined]
        return len(values) if values and all(v is True for v in values.values()) else 0

    def measure() -> None:
        for _round in range(5):
            for fault, sig, role in (("killed", signal.SIGKILL, "talker"), ("hung", signal.SIGUSR1, "laser")):
                nodes = wait_for(lambda: (lambda n: n if len(n) == 4 else None)(nodes_of(supervisor.pid)), 60)
                assert nodes and wait_for(healthy_count, 60)
                time.sleep(1.0)
                before = recovered()
                began = time.time()
                os.kill(nodes[role], sig)
                assert wait_for(lambda: recovered() > before, 60, step=0.02)
                done = [e for e in read_events(events) if e.KIND is EventKind.RECOVERED][-1]
                figures[fault].append(done.at - began)

    try:
        assert wait_for(lambda: events.exists() and healthy_count() >= 8, 90)
        benchmark.pedantic(measure, rounds=1, iterations=1)
    finally:
        supervisor.send_signal(signal.SIGTERM)
        supervisor.communicate(timeout=60)
        robot.close()
    for fault, seconds in figures.items():
        print(
            f"\nROS 2 example, node {fault}: fault to healthy median {statistics.median(seconds):.2f} s"
            f" of {len(seconds)} ({', '.join(f'{s:.2f}' for s in seconds)}) ({_load()})"
        )
    benchmark.extra_info["fault_to_healthy"] = figures


@pytest.mark.timeout(600)
def test_bench_supervisor_cpu_watching_a_ros2_graph_at_100_samples_per_second(tmp_path: Path, benchmark: Any) -> None:
    """The supervisor's own CPU while the example robot publishes about 100 samples/s on the observed
    topics (talker and laser at 33 Hz, the follower answering each scan), over 30 s once healthy."""
    import re
    import shutil

    import psutil

    example = tmp_path / "ros2"
    shutil.copytree(REPO / "examples" / "ros2", example, ignore=shutil.ignore_patterns("__pycache__"))
    model = example / "robot.xml"
    text = model.read_text()
    for role in ("talker", "laser"):
        text = re.sub(rf'(command="python nodes/ros2_node.py {role})', r"\1 --rate 33", text)
    model.write_text(text)
    robot = Robot()
    events = tmp_path / "events.jsonl"
    env = {
        **os.environ,
        "XDG_STATE_HOME": str(tmp_path / "state"),
        "MBD_ROS2_ROUTER": robot.endpoint,
        "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
    }
    supervisor = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(model),
            "--launch",
            "--connect",
            robot.endpoint,
            "--security",
            "none",
            "--events",
            str(events),
            "--history",
            str(tmp_path / "h.json"),
            "--duration",
            "300",
        ],
        cwd=example,
        env=env,
        text=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    figure: dict[str, float] = {}

    def healthy() -> bool:
        values: dict[str, Any] = {}
        for e in read_events(events) if events.exists() else []:
            if e.KIND is EventKind.OBSERVATION:
                values[e.atom] = e.value  # type: ignore[attr-defined]
        return len(values) >= 8 and all(v is True for v in values.values())

    def measure() -> None:
        process = psutil.Process(supervisor.pid)
        before, began = process.cpu_times(), time.monotonic()
        time.sleep(30.0)
        after, wall = process.cpu_times(), time.monotonic() - began
        figure["cpu_percent"] = 100.0 * ((after.user - before.user) + (after.system - before.system)) / wall
        figure["rss_mb"] = process.memory_info().rss / 1e6

    try:
        assert wait_for(healthy, 120)
        time.sleep(2.0)
        benchmark.pedantic(measure, rounds=1, iterations=1)
    finally:
        supervisor.send_signal(signal.SIGTERM)
        supervisor.communicate(timeout=60)
        robot.close()
    print(
        f"\nsupervisor of the ROS 2 example at ~100 samples/s: {figure['cpu_percent']:.2f} % of one core, "
        f"{figure['rss_mb']:.1f} MB RSS over 30 s ({_load()})"
    )
    benchmark.extra_info.update(figure)
