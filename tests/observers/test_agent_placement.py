"""The observers placed beside the data (an agent) or in the supervisor: the same atoms, in the same order.

The recorded traffic (``stack_traffic.jsonl.gz`` beside this file) is 18 s of the idle robot stack on
every key the model's Zenoh observers watch, with LASER killed at 12 s; the fields the
value observers read are kept, the other payloads are left out.  Both placements run the
model's observers on it with one fake clock: the supervisor's own monitor, and an agent's
monitor whose messages cross JSON into the supervisor's :class:`AgentView`.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import random
from pathlib import Path
from typing import Any, Callable

import pytest

from mbd.models.reader import load_model
from mbd.observers.agent import DEFAULT_TICK, MIN_TICK, AgentCore, observers_fingerprint, paced_tick
from mbd.observers.agent_source import AgentUnavailable, AgentView
from mbd.observers.monitor import Monitor
from mbd.sam_models import model_path

TRAFFIC = Path(__file__).parent / "stack_traffic.jsonl.gz"
TICK = 0.05
ZENOH_KINDS = {"periodic", "calls", "value", "conditional"}


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Sample:
    def __init__(self, payload: Any) -> None:
        data = json.dumps(payload).encode() if payload is not None else b"{}"
        self.payload = _Payload(data)


class _Payload:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def __len__(self) -> int:
        return len(self.data)

    def to_bytes(self) -> bytes:
        return self.data


class _Handle:
    def __init__(self, owner: ReplaySession, key: str, callback: Callable[[Any], None]) -> None:
        self.owner, self.key, self.callback = owner, key, callback

    def undeclare(self) -> None:
        self.owner.subscribers.remove((self.key, self.callback))


class ReplaySession:
    """What the observers subscribe on: recorded samples handed to the subscribers of their key."""

    def __init__(self) -> None:
        self.subscribers: list[tuple[str, Callable[[Any], None]]] = []

    def declare_subscriber(self, key: str, callback: Callable[[Any], None]) -> _Handle:
        self.subscribers.append((key, callback))
        return _Handle(self, key, callback)

    def deliver(self, key: str, payload: Any) -> None:
        for subscribed, callback in list(self.subscribers):
            if subscribed == key:
                callback(Sample(payload))


def traffic() -> list[tuple[float, str, Any]]:
    with gzip.open(TRAFFIC, "rt") as lines:
        return [(float(at), key, payload) for at, key, payload in map(json.loads, lines) if not key.startswith("#")]


def zenoh_model() -> Any:
    """sam_models/msl.xml with its Zenoh observers only (the process observers read /proc, not traffic)."""
    model = load_model(model_path("msl.xml"))
    kept = [d for d in model.observers if d.attributes.get("kind") in ZENOH_KINDS]
    return dataclasses.replace(model, observers=kept)


def replay(
    rows: list[tuple[float, str, Any]],
    start: float,
    end: float,
    on_tick: Callable[[float], None],
    clock: Clock,
    session: ReplaySession,
    tick: float = TICK,
) -> None:
    index = 0
    now = start
    while now <= end:
        while index < len(rows) and rows[index][0] <= now:
            at, key, payload = rows[index]
            clock.now = at  # a sample's arrival time is taken in its callback
            session.deliver(key, payload)
            index += 1
        clock.now = now
        on_tick(now)
        now = round(now + tick, 9)


def here(rows: list[tuple[float, str, Any]], model: Any, start: float, end: float) -> list[tuple[float, str, Any]]:
    """The supervisor's own monitor: its changes."""
    clock, session = Clock(), ReplaySession()
    clock.now = start
    monitor = Monitor(model, clock=clock, tick=TICK)
    monitor.setup(session)
    seen: list[tuple[float, str, Any]] = []
    replay(rows, start, end, lambda now: seen.extend((now, c.atom, c.value) for c in monitor.step(now)), clock, session)
    return seen


def beside(
    rows: list[tuple[float, str, Any]],
    model: Any,
    start: float,
    end: float,
    supervisor_model: Any = None,
    drop: Callable[[int], bool] = lambda seq: False,
) -> tuple[list[tuple[float, str, Any]], AgentView]:
    """The agent's monitor, its messages through JSON into the supervisor's view: the view's changes."""
    clock, session = Clock(), ReplaySession()
    clock.now = start
    core = AgentCore(lambda: Monitor(model, clock=clock, tick=TICK), session, observers_fingerprint(model), clock=clock)
    view = AgentView(observers_fingerprint(supervisor_model or model))
    seen: list[tuple[float, str, Any]] = []
    seen.extend((start, c.atom, c.value) for c in view.apply_state(json.loads(json.dumps(core.attach(start)))))

    def tick(now: float) -> None:
        message = core.step(now)
        if message is None or drop(message["seq"]):
            return
        changes = view.apply(json.loads(json.dumps(message)))
        if changes is None:  # out of sequence: the source asks for the state
            changes = view.apply_state(json.loads(json.dumps(core.attach(now))))
        seen.extend((now, c.atom, c.value) for c in changes)

    replay(rows, start, end, tick, clock, session)
    return seen, view


def test_the_recorded_traffic_holds_the_stack_and_a_fault() -> None:
    rows = traffic()
    keys = {key for _, key, _ in rows}
    assert {"robot/laser/scan", "robot/motion/delta", "robot/motion/drive/@trace"} <= keys
    assert max(at for at, key, _ in rows if key == "robot/laser/scan") < rows[-1][0] - 3  # LASER killed


def test_both_placements_report_the_same_atoms_in_the_same_order_on_recorded_traffic() -> None:
    rows = traffic()
    model = zenoh_model()
    start, end = rows[0][0], rows[-1][0] + 1.0
    local = here(rows, model, start, end)
    remote, _ = beside(rows, model, start, end)
    assert [(a, v) for _, a, v in local] == [(a, v) for _, a, v in remote]
    assert [t for t, _, _ in local] == [t for t, _, _ in remote]  # and at the same ticks
    # the run shows something: the start (unknown -> true) and the killed LASER (true -> false)
    assert ("correct(LaserScan)", True) in [(a, v) for _, a, v in local]
    assert ("correct(LaserScan)", False) in [(a, v) for _, a, v in local]


@pytest.mark.parametrize("offset", [0.0, 0.5, 1.7, 9.0])
def test_the_placements_agree_from_any_start_within_the_grace_and_after_it(offset: float) -> None:
    rows = traffic()
    model = zenoh_model()
    start = rows[0][0] + offset
    rows = [r for r in rows if r[0] >= start]
    local = here(rows, model, start, start + 6.0)
    remote, _ = beside(rows, model, start, start + 6.0)
    assert local == remote


def test_through_the_agent_a_silent_key_stays_unknown_during_the_grace_then_turns_false() -> None:
    rows = [r for r in traffic() if r[1] != "robot/laser/scan"]  # LaserScan never produced
    model = zenoh_model()
    start = rows[0][0]
    remote, view = beside(rows, model, start, start + 3.0)
    laser = [(t - start, v) for t, a, v in remote if a == "correct(LaserScan)"]
    grace = 1.0  # the declaration's default grace-ms
    assert laser and laser[0][1] is False and laser[0][0] >= grace  # unknown until the grace is over
    assert laser[0][0] <= grace + TICK + 1e-9
    assert view.values["correct(LaserScan)"] is False


def test_through_the_agent_a_periodic_loss_is_reported_within_one_period_and_a_tick() -> None:
    rows = traffic()
    model = zenoh_model()
    last = max(at for at, key, _ in rows if key == "robot/laser/scan")
    remote, _ = beside(rows, model, rows[0][0], rows[-1][0])
    period = next(
        float(d.attributes["period-ms"]) / 1000
        for d in model.observers
        if d.attributes.get("connection") == "LaserScan" and d.attributes["kind"] == "periodic"
    )
    falls = [t for t, a, v in remote if a == "correct(LaserScan)" and v is False and t > last]
    assert falls and falls[0] - last <= period + TICK + 1e-9


def test_a_lost_message_is_recovered_from_the_state_and_ends_in_the_same_picture() -> None:
    rows = traffic()
    model = zenoh_model()
    start, end = rows[0][0], rows[-1][0] + 1.0
    lost = random.Random(4).sample(range(1, 40), 6)
    local = here(rows, model, start, end)
    remote, view = beside(rows, model, start, end, drop=lambda seq: seq in lost)
    final: dict[str, Any] = {}
    for _, atom, value in local:
        final[atom] = value
    assert {a: v for a, v in view.values.items() if a in final} == final
    # what the supervisor saw is the local sequence with the lost messages' intermediate states skipped
    assert set((a, v) for _, a, v in remote) <= set((a, v) for _, a, v in local)


def test_an_agent_of_other_observers_is_refused() -> None:
    rows = traffic()
    model = zenoh_model()
    other = dataclasses.replace(model, observers=model.observers[:-1])
    with pytest.raises(AgentUnavailable):
        beside(rows, model, rows[0][0], rows[0][0] + 1.0, supervisor_model=other)


def test_an_agent_that_goes_silent_leaves_every_atom_unknown() -> None:
    rows = traffic()
    model = zenoh_model()
    _, view = beside(rows, model, rows[0][0], rows[0][0] + 3.0)
    assert any(v is not None for v in view.values.values())
    changes = view.forget(10.0)
    assert all(v is None for v in view.values.values())
    assert {c.atom for c in changes} and all(c.value is None for c in changes)
    assert view.apply({"agent": "x", "seq": 1, "changes": []}) is None  # the next message asks for the state


def declared(*observers: dict[str, str]) -> Any:
    model = load_model(model_path("msl.xml"))
    keep = [d for d in model.observers if d.attributes.get("kind") == "processes"][:1]
    return dataclasses.replace(
        model, observers=keep + [dataclasses.replace(keep[0], attributes=attrs) for attrs in observers]
    )


def test_the_agent_ticks_at_the_pace_of_the_models_shortest_period() -> None:
    assert paced_tick(zenoh_model()) == pytest.approx(0.1)  # msl.xml: 250 ms at the shortest
    fast = declared({"kind": "periodic", "connection": "CAN_1", "period-ms": "50"})
    assert paced_tick(fast) == pytest.approx(0.02)
    assert paced_tick(declared({"kind": "periodic", "connection": "CAN_1", "period-ms": "100"})) == pytest.approx(0.04)
    assert paced_tick(declared()) == DEFAULT_TICK  # no period declared: processes only
    assert paced_tick(declared({"kind": "periodic", "connection": "CAN_1", "period-ms": "1"})) == MIN_TICK


@pytest.mark.parametrize("period", [0.05, 0.1, 0.25, 0.4])
def test_a_loss_is_reported_within_one_and_a_half_periods_at_the_paced_tick(period: float) -> None:
    # samples at a quarter period for 3 s (past the start-up grace), then none; the agent steps
    # at its paced tick, each phase of the last sample against the ticks tried
    model = declared({"kind": "periodic", "connection": "CAN_1", "period-ms": f"{period * 1000:g}"})
    tick = paced_tick(model)
    key = str(model.connections["CAN_1"].key)
    for phase in (0.0, 0.3, 0.7, 0.99):
        clock, session = Clock(), ReplaySession()
        core = AgentCore(
            lambda: Monitor(model, clock=clock, tick=tick), session, observers_fingerprint(model), clock=clock
        )
        core.attach(0.0)
        samples = [round(k * period / 4 + phase * tick, 6) for k in range(int(3.0 / (period / 4)))]
        steps = [round(k * tick, 6) for k in range(int(6.0 / tick))]
        reported = None
        for at in sorted([(t, 0) for t in samples] + [(t, 1) for t in steps]):
            clock.now = at[0]
            if at[1] == 0:
                session.deliver(key, {})
                continue
            changes = (core.step(at[0]) or {}).get("changes", [])
            if any(atom == "correct(CAN_1)" and value is False for _, atom, value in changes):
                reported = at[0]
                break
        assert reported is not None
        assert reported - samples[-1] <= 1.5 * period, (period, tick, phase, reported - samples[-1])
