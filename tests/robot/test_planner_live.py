"""The planner on the real stack: find, get and kick the ball; findings and repairs of the supervisor.

Real child processes, Zenoh on a free loopback port, the CAN bus over socketcand.
The supervisor's side is played by the test: it publishes real
:mod:`mbd.events` JSON lines on the keys the supervisor daemon uses.
"""

from __future__ import annotations

import json
import math
import threading
import time
from typing import Any, Callable, Iterator

import pytest

from mbd.events import Finding, Repair, RepairStarted, event_to_json
from mbd.observers.session import open_session
from mbd.robot.keys import PLANNER_PLANS, SUPERVISOR_EVENTS, SUPERVISOR_FINDINGS
from mbd.robot.launcher.stack import Stack
from mbd.robot.planning.msl import OPPONENT_GOAL

pytestmark = pytest.mark.live


class Listener:
    """The simulator's ground truth and the planner's plans, as they come."""

    def __init__(self, endpoint: str) -> None:
        self.session = open_session(connect=[endpoint], role="supervisor")
        self.lock = threading.Lock()
        self.truth: list[tuple[float, dict[str, Any]]] = []
        self.plans: list[tuple[float, dict[str, Any]]] = []
        self._subs = [
            self.session.declare_subscriber("sim/truth", lambda s: self._keep(self.truth, s)),
            self.session.declare_subscriber(PLANNER_PLANS, lambda s: self._keep(self.plans, s)),
        ]

    def _keep(self, into: list[tuple[float, dict[str, Any]]], sample: Any) -> None:
        with self.lock:
            into.append((time.monotonic(), json.loads(sample.payload.to_bytes())))
            del into[:-5000]

    def publish(self, key: str, line: str) -> None:
        self.session.put(key, line)

    def wait(self, what: Callable[[], Any], timeout: float) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                found = what()
            if found:
                return found
            time.sleep(0.05)
        with self.lock:
            return what()

    def plans_since(self, since: float) -> list[dict[str, Any]]:
        return [p for at, p in self.plans if at >= since]

    def last_truth(self) -> dict[str, Any]:
        return self.truth[-1][1] if self.truth else {}

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self.session.close()


@pytest.fixture(scope="module")
def listener(shared_stack: Stack) -> Iterator[Listener]:
    watching = Listener(shared_stack.endpoint)
    try:
        yield watching
    finally:
        watching.close()


def _goal_distance(ball: list[float]) -> float:
    return math.hypot(OPPONENT_GOAL[0] - ball[0], OPPONENT_GOAL[1] - ball[1])


def test_the_robot_gets_the_ball_and_kicks_it_towards_the_goal(listener: Listener) -> None:
    hit = listener.wait(lambda: next(((at, t) for at, t in listener.truth if t.get("kick_hits", 0) >= 1), None), 90.0)
    assert hit, f"no kick hit the ball; plans: {[p for _, p in listener.plans][-10:]}"
    at, truth = hit
    before = truth["ball"]
    time.sleep(1.0)
    after = listener.wait(lambda: [t for a, t in listener.truth if a >= at + 1.0], 5.0)[0]
    assert after["kicks"] >= 1  # the kicker fired (CAN frame from KI)
    assert _goal_distance(after["ball"]) < _goal_distance(before) - 0.5, (before, after["ball"])
    problems = [p["problem"] for _, p in listener.plans]
    assert "get" in problems and "kick" in problems
    kicks = [p for _, p in listener.plans if p["problem"] == "kick" and p["outcome"] == "succeeded"]
    assert kicks


def _running(listener: Listener, names: tuple[str, ...], since: float) -> dict[str, Any] | None:
    return next(
        (p for p in reversed(listener.plans_since(since)) if p["outcome"] == "running" and p["problem"] in names), None
    )


def test_a_finding_naming_the_environment_aborts_the_plan_and_a_new_plan_follows(listener: Listener) -> None:
    start = time.monotonic()
    assert listener.wait(lambda: _running(listener, ("get", "kick", "watch"), start - 30.0), 60.0)
    finding = Finding(
        at=time.time(),
        diagnoses=(("env",),),
        observations={"obs_move(v)": False, "obs_obstacle(l)": True},
        detail="nothing to restart",
    )
    sent = time.monotonic()
    listener.publish(SUPERVISOR_FINDINGS, event_to_json(finding))
    aborted = listener.wait(
        lambda: next((p for p in listener.plans_since(sent) if p["outcome"] == "aborted"), None), 5.0
    )
    assert aborted, listener.plans_since(sent)
    assert "blocked(env)" in aborted["reason"]
    replanned = listener.wait(lambda: _running(listener, ("patrol-east", "patrol-west"), sent), 5.0)
    assert replanned, listener.plans_since(sent)
    took = max(at for at, p in listener.plans if p is replanned) - sent
    assert took < 3.0
    print(f"finding to new plan: {took:.2f} s")


def test_a_repair_in_progress_holds_the_robot_still_then_planning_goes_on(listener: Listener) -> None:
    start = time.monotonic()
    assert listener.wait(lambda: _running(listener, ("get", "patrol-east", "patrol-west"), start - 30.0), 60.0)
    listener.publish(
        SUPERVISOR_EVENTS,
        event_to_json(RepairStarted(at=time.time(), attempt="t1", stop_order=("BE", "MO"), start_order=("MO", "BE"))),
    )
    sent = time.monotonic()
    held = listener.wait(lambda: next((p for p in listener.plans_since(sent) if p["outcome"] == "aborted"), None), 5.0)
    assert held and "repair" in held["reason"]
    time.sleep(1.5)  # the wheels run down (motor lag, watchdog)
    pose_then = listener.last_truth()["pose"]
    time.sleep(1.5)
    truth = listener.last_truth()
    assert max(abs(w) for w in truth["wheels"]) < 0.02
    assert math.hypot(truth["pose"][0] - pose_then[0], truth["pose"][1] - pose_then[1]) < 0.02
    assert not [p for p in listener.plans_since(sent) if p["outcome"] == "running"]
    listener.publish(
        SUPERVISOR_EVENTS,
        event_to_json(
            Repair(at=time.time(), attempt="t1", outcome="repaired", stopped=("BE", "MO"), started=("MO", "BE"))
        ),
    )
    resumed = time.monotonic()
    assert listener.wait(
        lambda: next((p for p in listener.plans_since(resumed) if p["outcome"] == "running"), None), 5.0
    )
