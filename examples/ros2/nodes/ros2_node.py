"""ROS-2-shaped nodes on rmw_zenoh's wire, without ROS: the example robot's processes.

    python examples/ros2/nodes/ros2_node.py ROLE --router tcp/127.0.0.1:7447 [--name /ns/node]

Roles: ``talker`` publishes ``/chatter`` (std_msgs/msg/String); ``listener`` subscribes
to it and serves ``<node>/get_count`` (std_srvs/srv/Trigger); ``laser`` publishes
``/scan`` (sensor_msgs/msg/LaserScan; ``ranges[0]`` read from ``--range-file`` when it
exists, else 2.0); ``follower`` subscribes to ``/scan`` and publishes ``/cmd_vel``
(geometry_msgs/msg/Twist, ``linear.x`` = half the nearest range); ``bench`` declares
``--nodes`` nodes of ``--topics`` publishers each.  ``--lifecycle`` makes the node a
managed node: it serves ``<node>/get_state`` and ``<node>/change_state`` and publishes
only while active.  SIGUSR1 hangs the node (it stays alive, publishes nothing and
answers nothing); SIGUSR2 resumes it.  Prints ``ready <node>`` once declared.

Each process is one Zenoh peer as rmw_zenoh makes it: it listens on a loopback port
of its own, connects to the router, multicast scouting off, gossip on.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from mbd.observers.ros2.participant import Participant
from mbd.observers.ros2.wire import message

ROLES = ("talker", "listener", "laser", "follower", "bench")
#: lifecycle_msgs/msg/State ids.
UNCONFIGURED, INACTIVE, ACTIVE = 1, 2, 3
#: transition id -> (from state, to state)
TRANSITIONS = {1: (UNCONFIGURED, INACTIVE), 2: (INACTIVE, UNCONFIGURED), 3: (INACTIVE, ACTIVE), 4: (ACTIVE, INACTIVE)}
LABELS = {UNCONFIGURED: "unconfigured", INACTIVE: "inactive", ACTIVE: "active"}


def session_config(router: str) -> zenoh.Config:
    config: zenoh.Config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "true")
    config.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    config.insert_json5("connect/endpoints", json.dumps([router]))
    return config


class Node:
    def __init__(self, args: argparse.Namespace, session: Any) -> None:
        self.args = args
        self.hung = threading.Event()
        self.stop = threading.Event()
        self.state = ACTIVE if not args.lifecycle else UNCONFIGURED
        self.count = 0
        self.nearest = math.inf
        self.participant = Participant(session, args.name or f"/{args.role}", domain=args.domain)
        self.publishers: list[tuple[Any, Any]] = []
        p = self.participant
        if args.lifecycle:
            p.service(f"{p.name}/get_state", "lifecycle_msgs/srv/GetState", self.get_state)
            p.service(f"{p.name}/change_state", "lifecycle_msgs/srv/ChangeState", self.change_state)
        role = args.role
        if role == "talker":
            self.publishers.append((p.publisher("/chatter", "std_msgs/msg/String"), self.chatter))
        elif role == "listener":
            p.subscription("/chatter", "std_msgs/msg/String", self.on_chatter)
            p.service(f"{p.name}/get_count", "std_srvs/srv/Trigger", self.get_count)
        elif role == "laser":
            self.publishers.append((p.publisher("/scan", "sensor_msgs/msg/LaserScan"), self.scan))
        elif role == "follower":
            p.subscription("/scan", "sensor_msgs/msg/LaserScan", self.on_scan)
            self.publishers.append((p.publisher("/cmd_vel", "geometry_msgs/msg/Twist"), self.twist))

    # -- services (answered only when not hung) -----------------------------

    def _wait_while_hung(self) -> None:
        while self.hung.is_set() and not self.stop.is_set():
            time.sleep(0.05)

    def get_state(self, request: Any) -> Any:
        self._wait_while_hung()
        state = message("lifecycle_msgs/msg/State", id=self.state, label=LABELS[self.state])
        return message("lifecycle_msgs/srv/GetState_Response", current_state=state)

    def change_state(self, request: Any) -> Any:
        self._wait_while_hung()
        move = TRANSITIONS.get(int(request.transition.id))
        ok = move is not None and move[0] == self.state
        if ok:
            assert move is not None
            self.state = move[1]
        return message("lifecycle_msgs/srv/ChangeState_Response", success=ok)

    def get_count(self, request: Any) -> Any:
        self._wait_while_hung()
        return message("std_srvs/srv/Trigger_Response", success=True, message=str(self.count))

    # -- subscriptions --------------------------------------------------------

    def on_chatter(self, msg: Any, attachment: Any) -> None:
        self.count += 1

    def on_scan(self, msg: Any, attachment: Any) -> None:
        self.nearest = float(min(msg.ranges)) if len(msg.ranges) else math.inf

    # -- messages -------------------------------------------------------------

    def stamp(self) -> Any:
        now = time.time_ns()
        return message(
            "std_msgs/msg/Header",
            stamp=message(
                "builtin_interfaces/msg/Time",
                sec=now // 1_000_000_000,
                nanosec=now % 1_000_000_000,
            ),
            frame_id=self.participant.node,
        )

    def chatter(self) -> Any:
        return message("std_msgs/msg/String", data=f"Hello World: {self.count}")

    def scan(self) -> Any:
        import numpy as np

        first = 2.0
        path = self.args.range_file
        if path and Path(path).exists():
            try:
                first = float(Path(path).read_text().strip())
            except ValueError:
                pass
        ranges = np.full(8, 3.0, dtype=np.float32)
        ranges[0] = first
        return message(
            "sensor_msgs/msg/LaserScan",
            header=self.stamp(),
            angle_min=-1.57,
            angle_max=1.57,
            angle_increment=3.14 / 8,
            range_min=0.1,
            range_max=10.0,
            ranges=ranges,
        )

    def twist(self) -> Any:
        speed = 0.0 if math.isinf(self.nearest) else self.nearest / 2
        return message("geometry_msgs/msg/Twist", linear=message("geometry_msgs/msg/Vector3", x=speed))

    def run(self) -> None:
        period = 1.0 / self.args.rate
        deadline = time.monotonic()
        while not self.stop.is_set():
            if not self.hung.is_set() and self.state == ACTIVE:
                for publisher, make in self.publishers:
                    publisher.publish(make())
                self.count += 1 if self.args.role == "talker" else 0
            deadline += period
            self.stop.wait(max(0.0, deadline - time.monotonic()))


def bench(args: argparse.Namespace, session: Any) -> list[Participant]:
    nodes = []
    for n in range(args.nodes):
        node = Participant(session, f"/bench/node_{n}", domain=args.domain)
        for t in range(args.topics):
            node.publisher(f"/bench/topic_{n}_{t}", "std_msgs/msg/String")
        node.subscription(f"/bench/topic_{(n + 1) % args.nodes}_0", "std_msgs/msg/String", lambda m, a: None)
        nodes.append(node)
    return nodes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=ROLES)
    parser.add_argument(
        "--router",
        default=os.environ.get("MBD_ROS2_ROUTER", "tcp/127.0.0.1:7447"),
        help="the Zenoh router (default $MBD_ROS2_ROUTER, else tcp/127.0.0.1:7447)",
    )
    parser.add_argument("--name", default=None, help="fully qualified node name (default /ROLE)")
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    parser.add_argument("--rate", type=float, default=10.0, help="messages per second (default 10)")
    parser.add_argument("--range-file", default=None)
    parser.add_argument("--lifecycle", action="store_true")
    parser.add_argument("--nodes", type=int, default=50)
    parser.add_argument("--topics", type=int, default=4)
    args = parser.parse_args()
    session = zenoh.open(session_config(args.router))
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    if args.role == "bench":
        nodes = bench(args, session)
        print(f"ready {len(nodes)} nodes", flush=True)
        stop.wait()
        for each in nodes:
            each.close()
        session.close()  # type: ignore[no-untyped-call]
        return 0
    node = Node(args, session)
    node.stop = stop
    signal.signal(signal.SIGUSR1, lambda *_: node.hung.set())
    signal.signal(signal.SIGUSR2, lambda *_: node.hung.clear())
    print(f"ready {node.participant.name}", flush=True)
    node.run()
    node.participant.close()
    session.close()  # type: ignore[no-untyped-call]
    return 0


if __name__ == "__main__":
    sys.exit(main())
