"""The fault-free stack: healthy, at its declared rates, every observation correct (one shared stack)."""

from __future__ import annotations

import collections
import json
import time
from typing import Callable

import pytest
import zenoh

import mbd
from mbd.models.reader import load_model
from mbd.observers.session import open_session, trace_key
from mbd.robot.keys import CALL_KEYS, EVENT_KEYS
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.predictions import predicted_observations

from .robot_watch import Watch

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MODEL = load_model(DEFAULT_MODEL)
SAM_ATOMS = set(predicted_observations(MODEL, "none", "MO"))
#: The declared rate (Hz) of every connection: its ``rate-hz`` in msl.xml.
RATES = {name: float(c.attributes["rate-hz"]) for name, c in MODEL.connections.items()}


def sam(values: dict[str, bool | None]) -> dict[str, bool | None]:
    return {atom: values.get(atom) for atom in SAM_ATOMS}


def test_stack_comes_up_healthy_and_every_connection_runs_at_its_declared_rate(shared_stack: Stack) -> None:
    assert shared_stack.healthy()
    session = open_session(connect=[shared_stack.endpoint])
    counts: collections.Counter[str] = collections.Counter()
    keys = {
        name: c.key if c.kind == "event" else trace_key(str(c.key))
        for name, c in MODEL.connections.items()
        if c.key is not None
    }
    assert set(keys) == set(RATES) == set(EVENT_KEYS) | {"MotorSpeeds", "DriveCommand", "Action"}

    def counter(name: str) -> Callable[[zenoh.Sample], None]:
        return lambda sample: counts.update([name])

    subscribers = [session.declare_subscriber(key, counter(name)) for name, key in keys.items()]
    try:
        time.sleep(1.0)
        counts.clear()
        time.sleep(4.0)
    finally:
        for subscriber in subscribers:
            subscriber.undeclare()
        session.close()
    for name, rate in RATES.items():
        assert counts[name] / 4.0 >= 0.6 * rate, (name, dict(counts))


def test_healthy_stack_shows_every_observation_correct_and_no_diagnosis(shared_watch: Watch) -> None:
    values = shared_watch.wait_for(lambda v: all(v.get(a) is True for a in SAM_ATOMS), timeout=8.0)
    assert sam(values) == {atom: True for atom in SAM_ATOMS}
    result = mbd.Diagnoser(MODEL).diagnose({a: v for a, v in sam(values).items() if v is not None})
    assert result.consistent and result.diagnoses == [[]]


def test_a_kick_call_reaches_the_kicker_controller_over_can(shared_stack: Stack) -> None:
    session = open_session(connect=[shared_stack.endpoint], role="stack")  # a method call, as BE makes it
    kicks: list[int] = []
    subscriber = session.declare_subscriber(
        "sim/truth", lambda s: kicks.append(json.loads(s.payload.to_bytes())["kicks"])
    )
    try:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not (kicks and kicks[-1] >= 1):
            replies = list(session.get(CALL_KEYS["Kick"], payload=json.dumps({"power": 200}), timeout=2.0))
            assert replies and replies[0].ok is not None
            time.sleep(0.5)
        assert kicks and kicks[-1] >= 1
    finally:
        subscriber.undeclare()
        session.close()
