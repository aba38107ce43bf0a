"""A sample that cannot be read makes the observation unknown for a while, said once.

Periodic and conditional observers with ``payload="json"`` (what the robot stack's observers
get) and value observers: a sample that is not one JSON object, or lacks the field, is neither
a production nor a value.  The periodic rule is checked against a brute force on random runs of
readable and unreadable samples (hypothesis).
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.observers.conditional import ConditionalObserver
from mbd.observers.observer import UNREADABLE_HOLD_S, unreadable_reason
from mbd.observers.periodic import PeriodicObserver
from mbd.observers.value import ValueObserver
from mbd.testing import MockClock

from .observer_helpers import declaration, robot_model

ATOM = "correct(MotionDelta)"
GOOD = b'{"delta": [0, 0, 0], "seq": 1}'
PERIOD = 0.1


def periodic(clock: MockClock, payload: str = "json") -> PeriodicObserver:
    observer = PeriodicObserver(
        declaration("periodic", connection="MotionDelta", period_ms=str(PERIOD * 1000), grace_ms="0", payload=payload),
        robot_model(),
    )
    observer.setup(None, clock)
    return observer


def test_what_cannot_be_read_is_named() -> None:
    assert unreadable_reason(GOOD) is None
    assert "not JSON" in (unreadable_reason(b"\x00garbage") or "")
    assert "not an object" in (unreadable_reason(b"[1, 2]") or "")
    assert "not JSON" in (unreadable_reason(b"\xff\xfe") or "")


def test_a_run_of_unreadable_samples_makes_the_connection_unknown_and_is_said_once() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    said: list[str] = []
    observer.on_problem = said.append
    observer.notify("sample", GOOD)
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    for _ in range(20):  # 1 s of garbage at 20 Hz, the owner silent
        observer.notify("sample", b"not json at all")
        assert observer.evaluate(clock.advance(0.05)) == {ATOM: None}
    assert len(said) == 1 and "cannot be read" in said[0] and ATOM in said[0]
    assert observer.problems == said
    clock.advance(UNREADABLE_HOLD_S)
    assert observer.evaluate(clock.now) == {ATOM: False}  # garbage was no production: stopped
    observer.notify("sample", GOOD)
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    observer.notify("sample", b"[]")  # a new run: said again
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: None}
    assert len(said) == 2


def test_without_payload_json_any_sample_counts_as_produced() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock, payload="any")
    observer.notify("sample", None)  # the subscriber does not even keep the bytes
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}


def brute_force(events: list[tuple[float, bool]], start: float, now: float) -> bool | None:
    """The periodic rule over the readable samples, unknown within the hold of an unreadable one."""
    past = [(at, readable) for at, readable in events if at <= now]
    if any(not readable and at <= now < at + UNREADABLE_HOLD_S for at, readable in past):
        return None
    produced = [at for at, readable in past if readable]
    if not produced:
        return None if now <= start + PERIOD else False
    return now <= max(produced) + PERIOD


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 40), st.booleans()), max_size=40))
def test_the_periodic_rule_with_unreadable_samples_matches_a_brute_force(steps: list[tuple[int, bool]]) -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    start = clock.now
    events: list[tuple[float, bool]] = []
    for gap, readable in steps:
        clock.advance(gap * 0.01)
        observer.notify("sample", GOOD if readable else b"{broken")
        events.append((clock.now, readable))
        assert observer.evaluate(clock.now) == {ATOM: brute_force(events, start, clock.now)}
        later = clock.now + 0.005
        assert observer.evaluate(later) == {ATOM: brute_force(events, start, later)}


def test_a_value_sample_without_its_field_makes_the_atom_unknown_for_a_while() -> None:
    clock = MockClock(100.0)
    observer = ValueObserver(
        declaration("value", connection="Odometry", atom="obs_move(v)", field="speed", threshold="1", grace_ms="0"),
        robot_model(),
    )
    observer.setup(None, clock)
    observer.notify("sample", b'{"speed": 2}')
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": True}
    for payload in (b'{"other": 1}', b"nonsense", b'{"speed": "fast"}'):
        observer.notify("sample", payload)
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": None}
    assert len(observer.problems) == 1
    clock.advance(UNREADABLE_HOLD_S)
    observer.notify("sample", b'{"speed": 0.5}')
    assert observer.evaluate(clock.advance(0.01)) == {"obs_move(v)": False}


def test_an_unreadable_response_makes_the_conditional_observation_unknown() -> None:
    clock = MockClock(100.0)
    observer = ConditionalObserver(
        declaration(
            "conditional", connection="MotionDelta", after="Odometry", within_ms="200", grace_ms="0", payload="json"
        ),
        robot_model(),
    )
    observer.setup(None, clock)
    observer.notify("trigger", GOOD)
    observer.notify("response", GOOD)
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    observer.notify("response", b"\x00\x01")
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: None}
    assert len(observer.problems) == 1
