"""The observer agent on real Zenoh sessions: a hub-side agent, a supervisor-side source, a real publisher.

The agent runs on the session that listens (as in the stack's hub), the source on a
client session connected to it, the publisher in a child process that is killed.
"""

from __future__ import annotations

import time
import uuid
from typing import Any, Callable, Iterator

import pytest

from mbd.observers.agent import ObserverAgent
from mbd.observers.agent_source import AgentSource, attach_agent
from mbd.observers.session import free_endpoint, make_config, open_session

from . import test_observers_integration as integration
from .observer_helpers import declaration, robot_model
from .test_observers_integration import CHILDREN, Child

children = integration.children  # the fixture of child publishers, shared

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

PERIOD = 0.1


@pytest.fixture
def hub() -> Iterator[tuple[str, Any, Any]]:
    endpoint = free_endpoint()
    listening = open_session(listen=[endpoint])
    client = open_session(connect=[endpoint])
    try:
        yield endpoint, listening, client
    finally:
        client.close()
        listening.close()


def model_of(key: str, token: str) -> Any:
    return robot_model(
        declaration("periodic", connection="MotionDelta", key=key, period_ms=f"{PERIOD * 1000:g}", grace_ms="300"),
        declaration("liveliness", 8, component="MO", token=token),
    )


def wait_value(source: AgentSource, atom: str, value: bool | None, timeout: float) -> list[tuple[float, Any]]:
    seen: list[tuple[float, Any]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for change in source.step(time.monotonic()):
            seen.append((time.monotonic(), change))
        if source.values.get(atom) is value:
            return seen
        time.sleep(0.002)
    raise AssertionError(f"{atom} did not become {value} within {timeout} s: {source.values}")


def test_a_supervisor_attached_to_an_agent_sees_a_stopped_publisher_within_one_and_a_half_periods(
    hub: tuple[str, Any, Any], children: Callable[..., Child]
) -> None:
    endpoint, listening, client = hub
    key, token = f"test/{uuid.uuid4().hex}/tick", f"test/{uuid.uuid4().hex}/alive"
    model = model_of(key, token)
    agent = ObserverAgent(model, listening, prefix=f"test/{uuid.uuid4().hex}/observers", tick=0.02)
    agent.start()
    try:
        source = AgentSource(model, client, prefix=agent.prefix, tick=0.02)
        woken: list[float] = []
        source.wake_on_change(lambda: woken.append(time.monotonic()))
        try:
            assert source.values == {"correct(MotionDelta)": None, "correct_processes(MO)": None}
            publisher = children(CHILDREN, "publish", endpoint, key, "20")
            wait_value(source, "correct(MotionDelta)", True, timeout=15)
            wait_value(source, "correct_processes(MO)", False, timeout=5)  # no token: false after the history wait
            settle = source.settle_times()
            assert settle["correct(MotionDelta)"] >= PERIOD
            time.sleep(0.5)
            source.step()
            publisher.kill()
            killed = time.monotonic()
            seen = wait_value(source, "correct(MotionDelta)", False, timeout=5)
            reported = seen[-1][0]
            # the last sample came at most 50 ms (20 Hz) before the kill; reported within 1.5 periods of it
            assert reported - killed <= 1.5 * PERIOD + 0.5, f"reported {reported - killed:.3f} s after the kill"
            assert woken, "the source woke its owner on arriving changes"
        finally:
            source.shutdown()
    finally:
        agent.stop()


def test_a_supervisor_gets_the_current_picture_when_it_attaches_later(
    hub: tuple[str, Any, Any], children: Callable[..., Child]
) -> None:
    endpoint, listening, client = hub
    key, token = f"test/{uuid.uuid4().hex}/tick", f"test/{uuid.uuid4().hex}/alive"
    model = model_of(key, token)
    agent = ObserverAgent(model, listening, prefix=f"test/{uuid.uuid4().hex}/observers", tick=0.02)
    agent.start()
    try:
        children(CHILDREN, "publish", endpoint, key, "20")
        first = AgentSource(model, client, prefix=agent.prefix, tick=0.02)
        wait_value(first, "correct(MotionDelta)", True, timeout=15)
        second = AgentSource(model, client, prefix=agent.prefix, tick=0.02)
        changes = second.step()
        assert ("correct(MotionDelta)", True) in [(c.atom, c.value) for c in changes]
        first.shutdown()
        second.shutdown()
    finally:
        agent.stop()


def test_no_agent_or_an_agent_of_other_observers_is_no_source(hub: tuple[str, Any, Any]) -> None:
    _endpoint, listening, client = hub
    model = model_of(f"test/{uuid.uuid4().hex}/tick", f"test/{uuid.uuid4().hex}/alive")
    assert attach_agent(model, client, prefix=f"test/{uuid.uuid4().hex}/observers", tick=0.05, timeout=0.5) is None
    other = robot_model(*model.observers[:1])
    agent = ObserverAgent(other, listening, prefix=f"test/{uuid.uuid4().hex}/observers")
    agent.start()
    try:
        assert attach_agent(model, client, prefix=agent.prefix, tick=0.05) is None
        attached = attach_agent(other, client, prefix=agent.prefix, tick=0.05)
        assert attached is not None
        attached.shutdown()
    finally:
        agent.stop()


def test_an_agent_that_stops_leaves_the_observations_unknown_and_a_new_one_is_attached(
    hub: tuple[str, Any, Any], children: Callable[..., Child]
) -> None:
    endpoint, listening, client = hub
    key, token = f"test/{uuid.uuid4().hex}/tick", f"test/{uuid.uuid4().hex}/alive"
    model = model_of(key, token)
    prefix = f"test/{uuid.uuid4().hex}/observers"
    agent = ObserverAgent(model, listening, prefix=prefix, tick=0.02, heartbeat=0.2)
    agent.start()
    children(CHILDREN, "publish", endpoint, key, "20")
    source = AgentSource(model, client, prefix=prefix, tick=0.02, silence=1.0)
    try:
        wait_value(source, "correct(MotionDelta)", True, timeout=15)
        agent.stop()
        wait_value(source, "correct(MotionDelta)", None, timeout=10)
        assert any("silent" in p for p in source.new_problems())
        again = ObserverAgent(model, listening, prefix=prefix, tick=0.02, heartbeat=0.2)
        again.start()
        try:
            wait_value(source, "correct(MotionDelta)", True, timeout=15)  # the new agent's state, then changes
        finally:
            again.stop()
    finally:
        source.shutdown()


def test_a_pumped_sample_keeps_the_time_the_router_stamped_on_it() -> None:
    import json

    import zenoh

    from mbd.observers.pumped import PumpClock, PumpedSession

    endpoint, key = free_endpoint(), f"test/{uuid.uuid4().hex}/stamped"
    config = make_config([endpoint], [])
    config.insert_json5("mode", json.dumps("router"))  # a router stamps what it receives, as the stack's hub does
    router = zenoh.open(config)
    client = open_session(connect=[endpoint])
    try:
        clock = PumpClock()
        pumped = PumpedSession(router, clock)
        arrivals: list[float] = []
        pumped.declare_subscriber(key, lambda sample: arrivals.append(clock()))
        deadline = time.monotonic() + 10
        while not arrivals and time.monotonic() < deadline:  # until the subscription reached the client
            sent = time.monotonic()
            client.put(key, b"{}")
            time.sleep(0.3)
            pumped.pump()
        assert arrivals, "no sample arrived"
        assert sent - 0.05 <= arrivals[-1] <= sent + 0.2  # when it arrived, not when it was pumped (0.3 s later)
        assert pumped.dropped_timestamps == 0
    finally:
        client.close()
        router.close()
