"""PL, the planner: runs the soccer robot's knowledge base Π (seed Chapters 4 and 5, Section 7.4).

Every cycle, while the world state is fresh (``in(PL, Action) = {WorldState}``),
PL grounds its predicates from WM's ``WorldState`` (with hysteresis,
:mod:`mbd.robot.planning.msl`), ticks the do-forever loop of Π
(:class:`mbd.robot.planning.executor.Agent`: select a problem whose precondition
holds, plan, execute with the invariant checked in parallel and the kernels
before each action) and calls BE's ``Action`` with the behaviour of the running
action.

The supervisor's side (seed Section 7.4): PL subscribes to
:data:`~mbd.robot.keys.SUPERVISOR_FINDINGS` and :data:`~mbd.robot.keys.SUPERVISOR_EVENTS`
(JSON lines of :mod:`mbd.events`).  A finding that names the
environment makes ``blocked(env)`` true, which breaks the running plan's
invariant: the plan is aborted and the loop replans.  Between a
``repair-started`` event and the next ``repair`` event a component is being
restarted: PL aborts its plan and holds the robot still (BE's ``stop``) instead
of acting on stale data, for at most :data:`HOLD_LIMIT` seconds.  At the start
PL stands still until the world state has been fresh for :data:`SETTLE` seconds.

Each plan PL starts or ends is published on :data:`~mbd.robot.keys.PLANNER_PLANS`.

In a fleet (the stack in a namespace, docs/fleet.md) PL also reads the other robots'
findings (:data:`~mbd.robot.keys.FLEET_FINDINGS`, through a session of its own without
a namespace) as information: a robot blocked where it stands is noted
(:meth:`~mbd.robot.planning.msl.MslGrounding.note_peer_finding`), never taken as
``blocked(env)`` of this robot.
"""

from __future__ import annotations

import json
import queue
import sys
import threading
import time
from typing import Any

import zenoh

from mbd.errors import ObservationError
from mbd.events import Finding, Repair, RepairStarted, event_from_json
from mbd.namespace import current_namespace
from mbd.robot.keys import FLEET_FINDINGS, PLANNER_PLANS, SUPERVISOR_EVENTS, SUPERVISOR_FINDINGS
from mbd.robot.planning.executor import Agent, PlanRecord
from mbd.robot.planning.msl import SPECS, MslGrounding, behaviour_for, knowledge_base, msl_task
from mbd.robot.planning.strips import GroundAction
from mbd.robot.services.base import Service, run_service
from mbd.robot.transport import open_client, stack_endpoint

__all__ = ["Planner", "BehaviourActuator", "HOLD_LIMIT", "SETTLE", "main"]

#: Longest hold for a repair whose end event never comes (seconds).
HOLD_LIMIT = 60.0
#: The world state must have been fresh this long before the first plan (seconds): the
#: ball's track and the grounded predicates settle while the robot stands.
SETTLE = 4.0


class BehaviourActuator:
    """The executor's actuator: remembers the running action; PL sends its behaviour to BE."""

    def __init__(self) -> None:
        self.action: GroundAction | None = None
        self.serial = 0

    def start(self, action: GroundAction, now: float) -> None:
        self.action = action
        self.serial += 1

    def step(self, action: GroundAction, now: float) -> bool:
        return True

    def halt(self, now: float) -> None:
        self.action = None


class Planner(Service):
    component = "PL"

    def __init__(self, session: zenoh.Session) -> None:
        super().__init__(session)
        self.subscribe("WorldState")
        self.subscribe("Findings", key=SUPERVISOR_FINDINGS, every=True)
        self.subscribe("SupervisorEvents", key=SUPERVISOR_EVENTS, every=True)
        self._plans = session.declare_publisher(PLANNER_PLANS)
        self.namespace = current_namespace()
        self._peers: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        self._fleet: zenoh.Session | None = None
        if self.namespace is not None:  # a session without a namespace sees every robot's findings
            self._fleet = open_client(stack_endpoint(), role="stack", namespace="")
            self._fleet.declare_subscriber(FLEET_FINDINGS, self._on_peer_finding)
        self.grounding = MslGrounding()
        self.actuator = BehaviourActuator()
        self.agent: Agent | None = None
        self.holding_since: float | None = None
        self.fresh_since: float | None = None
        # Reading the domain takes a while on a loaded machine: PL is alive (and holds the
        # robot still) meanwhile, so its Action calls start with its liveliness token.
        self._loader = threading.Thread(target=self._load, name="PL-domain", daemon=True)
        self._loader.start()

    def _load(self) -> None:
        agent = Agent(
            msl_task(),
            knowledge_base(),
            SPECS,
            self.actuator,
            self.grounding,
            clock=time.monotonic,
            on_record=self._announce,
        )
        self.agent = agent  # one assignment: the loop sees None or the whole agent

    def _announce(self, record: PlanRecord) -> None:
        data = {
            "problem": record.problem,
            "plan": list(record.plan),
            "outcome": record.outcome.value,
            "reason": record.reason,
            "skipped": list(record.skipped),
            "at": round(time.time(), 3),
            "started": round(record.started, 3),
            "ended": None if record.ended is None else round(record.ended, 3),
        }
        print(f"PL: {data['problem']} {data['outcome']} {' '.join(record.plan)} {record.reason}".rstrip(), flush=True)
        self._plans.put(json.dumps(data))

    def _on_peer_finding(self, sample: zenoh.Sample) -> None:  # Zenoh's thread: only enqueue
        robot = str(sample.key_expr).split("/", 1)[0]
        if robot != self.namespace:
            self._peers.put((robot, sample.payload.to_bytes()))

    def _peer_findings(self, now: float) -> None:
        while not self._peers.empty():
            robot, payload = self._peers.get_nowait()
            try:
                event = event_from_json(payload.decode("utf-8", "replace"))
            except ObservationError:
                continue
            if isinstance(event, Finding) and self.grounding.note_peer_finding(robot, event.diagnoses, now):
                print(
                    f"PL: {robot} reports {[list(d) for d in event.diagnoses]}: noted, not a fault of ours", flush=True
                )

    def close(self) -> None:
        if self._fleet is not None:
            self._fleet.close()
            self._fleet = None

    def _supervisor(self, now: float) -> None:
        self._peer_findings(now)
        lines = self.inbox.drain("Findings") + self.inbox.drain("SupervisorEvents")
        for payload in lines:
            try:
                event = event_from_json(json.dumps(payload))
            except ObservationError:
                continue  # not an event: ignored
            if isinstance(event, Finding):
                if self.grounding.note_finding(event.diagnoses, now):
                    print(f"PL: finding {[list(d) for d in event.diagnoses]}: blocked(env)", flush=True)
            elif isinstance(event, RepairStarted):
                if self.holding_since is None:
                    print(f"PL: repair of {' '.join(event.start_order)} started: holding still", flush=True)
                self.holding_since = now
                if self.agent is not None:
                    self.agent.interrupt("a repair is in progress")
            elif isinstance(event, Repair) and self.holding_since is not None:
                print(f"PL: repair {event.outcome}: planning again", flush=True)
                self.holding_since = None

    def step(self) -> None:
        now = time.monotonic()
        self._supervisor(now)
        state = self.inbox.fresh("WorldState")
        if state is None:
            self.fresh_since = None
            return
        if self.fresh_since is None:
            self.fresh_since = now
        self.grounding.note_state(state, now)
        if self.holding_since is not None and now - self.holding_since > HOLD_LIMIT:
            self.holding_since = None
        if self.holding_since is not None or self.agent is None or now - self.fresh_since < SETTLE:
            request: dict[str, Any] = {"action": "stop"}
        else:
            self.agent.tick()
            request = behaviour_for(self.actuator.action, state, self.actuator.serial)
        self.call("Action", request)


def main() -> int:
    return run_service(Planner)


if __name__ == "__main__":
    sys.exit(main())
