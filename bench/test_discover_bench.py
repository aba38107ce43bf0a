"""``mbd discover``: the whole command's wall time against the ``--duration`` it watches.

The system is examples/zenoh (a router and three programs publishing at 20, 10 and 2 Hz,
with liveliness tokens, no credentials) on a fresh loopback port.  Each round runs the
whole command as a user does (interpreter start, imports, session, watch, process scan,
write); the baseline is a process that only sleeps the same duration, so the ratio is
the command's overhead over the watch itself.  A second figure is the model-making step
alone (inference and XML) on a generated graph of 50 nodes and 200 topics, and the
whole ``--ros2`` command on the ROS-2-shaped pipeline of examples/ros2/nodes.  Run:
``pytest bench/test_discover_bench.py --benchmark-group-by=group -s`` (the load average
is printed beside each figure).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.observers.discover.infer import infer
from mbd.observers.discover.system import Participant, Seen, Topic
from mbd.observers.discover.writer import model_text
from mbd.observers.session import free_endpoint
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

ROOT = Path(__file__).resolve().parents[1]
NODE = ROOT / "examples" / "zenoh" / "node.py"
MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]
DURATION = 3.0


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory: Any) -> Iterator[str]:
    where = free_endpoint()
    folder = tmp_path_factory.mktemp("discover-bench")
    started = []

    def start(*args: str) -> None:
        started.append(
            popen_dying_with_parent(
                [sys.executable, str(NODE), *args],
                start_new_session=True,
                cwd=folder,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )

    start("--router", where, "--name", "hub")
    port = int(where.rsplit(":", 1)[1])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.1)
    start(
        "--connect",
        where,
        "--name",
        "sensor",
        "--token",
        "demo/alive/sensor",
        "--publish",
        "demo/sensor/scan@20",
        "--publish",
        "demo/sensor/status@2",
    )
    start("--connect", where, "--name", "filter", "--token", "demo/alive/filter", "--publish", "demo/filter/cloud@10")
    start("--connect", where, "--name", "logger", "--token", "demo/alive/logger")
    time.sleep(2.0)
    try:
        yield where
    finally:
        for process in started:
            stop_process_group(process, timeout=1)


@pytest.mark.benchmark(group="discover-wall-3s")
def test_discover_of_the_example_whole_command(
    benchmark: Any, endpoint: str, tmp_path: Path, record_result: Any
) -> None:
    out = tmp_path / "m.xml"

    def run() -> float:
        started = time.monotonic()
        done = subprocess.run(
            [
                *MBD,
                "discover",
                "--connect",
                endpoint,
                "--security",
                "none",
                "--duration",
                f"{DURATION:g}",
                "-o",
                str(out),
            ],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr
        return time.monotonic() - started

    wall = benchmark.pedantic(run, rounds=3, iterations=1)
    assert "3 components" in subprocess.run([*MBD, "validate", str(out)], capture_output=True, text=True).stdout
    median = benchmark.stats.stats.median
    print(
        f"\nmbd discover --duration {DURATION:g}: wall {median:.2f} s median of 3 (last {wall:.2f} s),"
        f" {median - DURATION:+.2f} s beyond --duration; {_load()}"
    )
    record_result("discover-wall-3s", "ours", benchmark)


@pytest.fixture(scope="module")
def ros2_endpoint() -> Iterator[str]:
    """The ROS-2-shaped pipeline of examples/ros2/nodes: a router, talker, listener, laser, follower."""
    where = free_endpoint()
    nodes = ROOT / "examples" / "ros2" / "nodes"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    started = []

    def start(*argv: str) -> None:
        process = popen_dying_with_parent(
            [sys.executable, *argv], start_new_session=True, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL
        )
        assert process.stdout is not None and process.stdout.readline().startswith(b"ready")
        started.append(process)

    start(str(nodes / "router.py"), "--listen", where)
    for role in ("talker", "listener", "laser", "follower"):
        start(str(nodes / "ros2_node.py"), role, "--router", where, "--name", f"/{role}")
    time.sleep(1.0)
    try:
        yield where
    finally:
        for process in started:
            stop_process_group(process, timeout=1)


@pytest.mark.benchmark(group="discover-ros2-wall-3s")
def test_discover_of_the_ros2_example_whole_command(
    benchmark: Any, ros2_endpoint: str, tmp_path: Path, record_result: Any
) -> None:
    out = tmp_path / "robot.xml"

    def run() -> None:
        done = subprocess.run(
            [
                *MBD,
                "discover",
                "--ros2",
                "--connect",
                ros2_endpoint,
                "--security",
                "none",
                "--duration",
                f"{DURATION:g}",
                "-o",
                str(out),
            ],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr

    benchmark.pedantic(run, rounds=3, iterations=1)
    assert "4 components" in subprocess.run([*MBD, "validate", str(out)], capture_output=True, text=True).stdout
    median = benchmark.stats.stats.median
    print(
        f"\nmbd discover --ros2 --duration {DURATION:g}: wall {median:.2f} s median of 3,"
        f" {median - DURATION:+.2f} s beyond --duration; {_load()}"
    )
    record_result("discover-ros2-wall-3s", "ours", benchmark)


@pytest.mark.benchmark(group="discover-wall-3s")
def test_discover_of_the_example_sleep_baseline(benchmark: Any, record_result: Any) -> None:
    benchmark.pedantic(
        subprocess.run, args=([sys.executable, "-c", f"import time; time.sleep({DURATION})"],), rounds=3, iterations=1
    )
    print(f"\nbaseline: a process sleeping {DURATION:g} s: {benchmark.stats.stats.median:.2f} s; {_load()}")
    record_result("discover-wall-3s", "baseline", benchmark)
    record_result("discover-ros2-wall-3s", "baseline", benchmark)


def _graph(nodes: int = 50, topics: int = 200) -> Seen:
    arrivals = tuple(i * 0.1 for i in range(100))
    table = {f"/t{j}": Topic(id=f"/t{j}", key=f"demo/t{j}", arrivals=arrivals) for j in range(topics)}
    participants = tuple(
        Participant(
            label=f"n{i}",
            token=f"demo/alive/n{i}",
            publishes=tuple(f"/t{j}" for j in range(topics) if j % nodes == i),
            subscribes=tuple(f"/t{(i * 7 + k) % topics}" for k in range(3)),
        )
        for i in range(nodes)
    )
    return Seen(participants, table, "tcp/127.0.0.1:7447", 10.0)


@pytest.mark.benchmark(group="discover-model-50-nodes-200-topics")
def test_model_of_fifty_nodes_and_two_hundred_topics(benchmark: Any, record_result: Any) -> None:
    seen = _graph()
    text = benchmark(lambda: model_text(infer(seen)))
    assert text.count("<component ") == 50 and text.count("<connection ") == 200
    print(f"\nmodel of 50 nodes, 200 topics: {benchmark.stats.stats.median * 1000:.1f} ms median; {_load()}")
    record_result("discover-model-50-nodes-200-topics", "ours", benchmark)
