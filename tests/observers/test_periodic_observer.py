"""Periodic, calls and conditional observers on a fake clock: exactly when they turn."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mbd.errors import ModelError
from mbd.observers.calls import CallsObserver
from mbd.observers.conditional import ConditionalObserver
from mbd.observers.periodic import PeriodicObserver
from mbd.observers.session import trace_key
from mbd.testing import MockClock

from .observer_helpers import MODEL_FILE, declaration, robot_model

ATOM = "correct(MotionDelta)"


def periodic(clock: MockClock, **attributes: str) -> PeriodicObserver:
    attributes.setdefault("grace_ms", "0")
    observer = PeriodicObserver(
        declaration("periodic", connection="MotionDelta", period_ms="100", **attributes),
        robot_model(),
    )
    observer.setup(None, clock)
    return observer


def test_periodic_observer_is_unknown_until_the_first_sample() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    assert observer.atoms == (ATOM,)
    assert observer.key == "test/motion/delta"
    assert observer.evaluate(clock.advance(0.05)) == {ATOM: None}
    observer.notify("sample")
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}


def test_periodic_observer_reports_incorrect_after_missed_period() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    observer.notify("sample")
    last = clock.now
    clock.now = last + 0.100
    assert observer.evaluate(clock.now) == {ATOM: True}  # exactly one period old: still fine
    clock.now = last + 0.1001
    assert observer.evaluate(clock.now) == {ATOM: False}
    observer.notify("sample")
    assert observer.evaluate(clock.now) == {ATOM: True}  # back at the next sample


def test_periodic_observer_without_any_sample_turns_false_after_one_period() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    start = clock.now
    assert observer.evaluate(start + 0.1) == {ATOM: None}
    assert observer.evaluate(start + 0.1001) == {ATOM: False}


def test_periodic_observer_stays_silent_during_start_up_grace() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock, grace_ms="1000")
    start = clock.now
    assert observer.evaluate(start + 0.5) == {ATOM: None}
    assert observer.evaluate(start + 0.999) == {ATOM: None}
    assert observer.evaluate(start + 1.0) == {ATOM: False}  # the grace is over


def test_periodic_observer_reports_true_during_grace_and_keeps_it() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock, grace_ms="1000")
    observer.notify("sample", at=clock.now + 0.01)
    assert observer.evaluate(clock.advance(0.02)) == {ATOM: True}
    # The publisher pauses within the grace: the missed period is not reported yet.
    assert observer.evaluate(clock.advance(0.5)) == {ATOM: True}
    assert observer.evaluate(clock.advance(0.5)) == {ATOM: False}


def test_periodic_observer_debounce_needs_k_consecutive_readings() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock, debounce="3")
    observer.notify("sample")
    assert observer.evaluate(clock.now) == {ATOM: None}  # one true reading: not enough
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: None}
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    clock.advance(0.2)  # silent: readings are false from now on
    assert observer.evaluate(clock.now) == {ATOM: True}
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    observer.notify("sample")  # a single good reading breaks the streak
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    clock.advance(0.2)
    assert observer.evaluate(clock.now) == {ATOM: True}
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: True}
    assert observer.evaluate(clock.advance(0.01)) == {ATOM: False}


def test_periodic_observer_uses_arrival_time_not_evaluation_time() -> None:
    clock = MockClock(100.0)
    observer = periodic(clock)
    observer.notify("sample", at=clock.now)
    # Evaluated late: the sample arrived 150 ms ago, so the period is already missed.
    assert observer.evaluate(clock.advance(0.15)) == {ATOM: False}


def test_periodic_observer_without_period_is_a_model_error_naming_file_and_line() -> None:
    with pytest.raises(ModelError) as caught:
        PeriodicObserver(declaration("periodic", 12, connection="MotionDelta"), robot_model())
    assert str(caught.value).startswith(f"{MODEL_FILE}:12: ")
    assert "period-ms" in str(caught.value)


@pytest.mark.parametrize(
    "attributes, fragment",
    [
        ({"connection": "MotionDelta", "period_ms": "ten"}, "'ten' is not a number"),
        ({"connection": "MotionDelta", "period_ms": "0"}, "greater than 0"),
        ({"connection": "Nowhere", "period_ms": "100"}, "names no connection"),
        ({"connection": "CAN_1", "period_ms": "100"}, "has no Zenoh key"),
        ({"connection": "MotionDelta", "period_ms": "100", "perod_ms": "1"}, "unknown attribute 'perod-ms'"),
        ({"connection": "MotionDelta", "period_ms": "100", "debounce": "0"}, "at least 1"),
    ],
)
def test_periodic_observer_rejects_bad_declarations(attributes: dict[str, str], fragment: str) -> None:
    with pytest.raises(ModelError, match=fragment) as caught:
        PeriodicObserver(declaration("periodic", 3, **attributes), robot_model())
    assert str(caught.value).startswith(f"{MODEL_FILE}:3: ")


def test_periodic_observer_key_attribute_overrides_the_connection_key() -> None:
    observer = PeriodicObserver(
        declaration("periodic", connection="CAN_1", period_ms="10", key="hw/can/1"), robot_model()
    )
    assert observer.key == "hw/can/1"
    assert observer.atoms == ("correct(CAN_1)",)


def test_calls_observer_watches_the_trace_key_of_the_queryable() -> None:
    clock = MockClock(100.0)
    observer = CallsObserver(
        declaration("calls", connection="SetVelocity", period_ms="500", grace_ms="0"), robot_model()
    )
    observer.setup(None, clock)
    assert observer.trace == "test/motion/set_velocity/@trace" == trace_key("test/motion/set_velocity")
    assert observer.atoms == ("correct(SetVelocity)",)
    observer.notify("call")
    assert observer.evaluate(clock.advance(0.5)) == {"correct(SetVelocity)": True}
    assert observer.evaluate(clock.advance(0.001)) == {"correct(SetVelocity)": False}
    observer.notify("call")
    assert observer.evaluate(clock.now) == {"correct(SetVelocity)": True}


def conditional(clock: MockClock) -> ConditionalObserver:
    observer = ConditionalObserver(
        declaration("conditional", connection="MotionDelta", after="Odometry", within_ms="200", grace_ms="0"),
        robot_model(),
    )
    observer.setup(None, clock)
    return observer


def test_conditional_observer_is_unknown_before_any_trigger() -> None:
    clock = MockClock(100.0)
    observer = conditional(clock)
    assert (observer.key, observer.trigger_key) == ("test/motion/delta", "test/motion/odometry")
    observer.notify("response")  # a response without a trigger decides nothing
    assert observer.evaluate(clock.advance(1.0)) == {ATOM: None}


def test_conditional_observer_reports_incorrect_when_no_response_within_n_ms() -> None:
    clock = MockClock(100.0)
    observer = conditional(clock)
    trigger = clock.now
    observer.notify("trigger")
    assert observer.evaluate(trigger + 0.2) == {ATOM: None}  # still waiting, in time
    assert observer.evaluate(trigger + 0.2001) == {ATOM: False}
    # A late response does not make it correct ...
    observer.notify("response", at=trigger + 0.3)
    assert observer.evaluate(trigger + 0.3) == {ATOM: False}
    # ... a trigger answered in time does.
    observer.notify("trigger", at=trigger + 1.0)
    observer.notify("response", at=trigger + 1.15)
    assert observer.evaluate(trigger + 1.2) == {ATOM: True}


def test_conditional_observer_oldest_pending_trigger_decides() -> None:
    clock = MockClock(100.0)
    observer = conditional(clock)
    start = clock.now
    observer.notify("trigger", at=start)
    observer.notify("trigger", at=start + 0.15)
    observer.notify("response", at=start + 0.25)  # in time for the second, late for the first
    assert observer.evaluate(start + 0.25) == {ATOM: False}


#: What a periodic key carries: readable objects, samples that are no object, garbage, no payload.
_PAYLOADS = [b'{"seq": 1}', b"[1, 2]", b"\xff\x00", b'{"x": NaN}', None, b'"text"', b"{" * 3]


@given(
    st.lists(
        st.tuples(st.floats(min_value=0.0, max_value=5.0), st.sampled_from(_PAYLOADS)),
        max_size=30,
    ),
    st.integers(min_value=0, max_value=30),
)
def test_a_periodic_observer_taking_its_samples_in_one_loop_ends_as_one_event_at_a_time(
    events: list[tuple[float, bytes | None]], split: int
) -> None:
    from mbd.observers.observer import Observer

    clock = MockClock(100.0)
    fast, slow = periodic(clock, payload="json"), periodic(clock, payload="json")
    # two drains (the monitor may evaluate between two pumps), arrival times in any order
    for part in (events[:split], events[split:]):
        for at, payload in part:
            fast.inbox.append((100.0 + at, "sample", payload))
            slow.inbox.append((100.0 + at, "sample", payload))
        fast.take_events()
        Observer.take_events(slow)  # one on_event per sample: the definition
        assert (fast.last_at, fast.count, fast.unreadable_until) == (slow.last_at, slow.count, slow.unreadable_until)
        assert fast.problems == slow.problems
