"""An observer subscribes through ``Observer.subscribe``: it declares, owns and notifies.

The stock kinds and the documented example kind go through it, on the monitor's shared
session (one Zenoh subscriber a key) as on a plain one.
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any, Callable

import pytest
import zenoh

from mbd.observers.conditional import ConditionalObserver
from mbd.observers.liveliness import LivelinessObserver
from mbd.observers.observer import Observer
from mbd.observers.periodic import PeriodicObserver
from mbd.observers.session import free_endpoint, open_session
from mbd.observers.shared import SharedSubscriptions
from mbd.observers.value import ValueObserver

from .observer_helpers import declaration, robot_model

ROOT = Path(__file__).resolve().parents[2]


class Handle:
    def __init__(self, log: list[str], key: str) -> None:
        self.log, self.key = log, key

    def undeclare(self) -> None:
        self.log.append(self.key)


class FakeLiveliness:
    def __init__(self, session: FakeSession) -> None:
        self.session = session

    def declare_subscriber(self, key: str, callback: Callable[[Any], None], **options: Any) -> Handle:
        self.session.declared.append(("liveliness", key, callback, options))
        return Handle(self.session.undeclared, key)


class FakeSession:
    """Records declarations; delivers samples by calling the recorded callbacks."""

    def __init__(self) -> None:
        self.declared: list[tuple[str, str, Callable[[Any], None], dict[str, Any]]] = []
        self.undeclared: list[str] = []

    def declare_subscriber(self, key: str, callback: Callable[[Any], None], **options: Any) -> Handle:
        self.declared.append(("subscriber", key, callback, options))
        return Handle(self.undeclared, key)

    def liveliness(self) -> FakeLiveliness:
        return FakeLiveliness(self)


class Sample:
    def __init__(self, payload: bytes = b"", kind: zenoh.SampleKind = zenoh.SampleKind.PUT, key: str = "k") -> None:
        self.payload, self.kind, self.key_expr = payload, kind, key


class Counting(Observer):
    kind = "counting"

    def __init__(self) -> None:
        super().__init__(declaration("counting", atom="seen(x)"))
        self.atoms = ("seen(x)",)
        self.events: list[tuple[float, str, Any]] = []

    def setup(self, session: Any, clock: Callable[[], float]) -> None:
        super().setup(session, clock)
        self.subscribe(session, "a/plain", "plain")
        self.subscribe(session, "a/bytes", "bytes", lambda sample: sample.payload)
        self.subscribe(
            session,
            "a/token",
            lambda sample: "alive" if sample.kind == zenoh.SampleKind.PUT else "gone",
            lambda sample: sample.key_expr,
            liveliness=True,
            history=True,
        )

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        self.events.append((at, kind, payload))

    def read(self, now: float) -> dict[str, bool | None]:
        return {"seen(x)": bool(self.events)}


def test_each_sample_becomes_one_event_stamped_by_the_clock_and_shutdown_undeclares_all() -> None:
    session = FakeSession()
    now = [5.0]
    observer = Counting()
    observer.setup(session, lambda: now[0])
    assert [(where, key, options) for where, key, _, options in session.declared] == [
        ("subscriber", "a/plain", {}),
        ("subscriber", "a/bytes", {}),
        ("liveliness", "a/token", {"history": True}),
    ]
    callbacks = {key: callback for _, key, callback, _ in session.declared}
    callbacks["a/plain"](Sample(b"ignored"))
    now[0] = 6.0
    callbacks["a/bytes"](Sample(b"\x01\x02"))
    callbacks["a/token"](Sample(kind=zenoh.SampleKind.DELETE, key="tok/1"))
    assert observer.evaluate(7.0) == {"seen(x)": True}
    assert observer.events == [(5.0, "plain", None), (6.0, "bytes", b"\x01\x02"), (6.0, "gone", "tok/1")]
    observer.shutdown()
    observer.shutdown()
    assert sorted(session.undeclared) == ["a/bytes", "a/plain", "a/token"]


def test_subscribing_before_setup_is_a_programming_error_named_after_the_observer() -> None:
    with pytest.raises(RuntimeError, match=r"counting:seen\(x\): subscribe\(\) before setup\(\)"):
        Counting().subscribe(FakeSession(), "a/plain")


def test_every_stock_zenoh_kind_subscribes_through_the_shared_session() -> None:
    model = robot_model()
    kinds: list[Observer] = [
        PeriodicObserver(declaration("periodic", connection="MotionDelta", period_ms="100"), model),
        ConditionalObserver(
            declaration("conditional", connection="Odometry", after="MotionDelta", within_ms="100"), model
        ),
        ValueObserver(
            declaration("value", connection="MotionDelta", field="x", threshold="1", atom="obs_move(v)"), model
        ),
        LivelinessObserver(declaration("liveliness", connection="MotionDelta", token="test/alive/*"), model),
    ]
    fake = FakeSession()
    shared = SharedSubscriptions(fake)
    for observer in kinds:
        observer.setup(shared, lambda: 1.0)
    assert shared.tried == ["test/motion/delta", "test/motion/odometry", "test/alive/* (liveliness)"]
    # one Zenoh subscriber a key: periodic, conditional's trigger and value share test/motion/delta
    assert sorted(key for where, key, _, _ in fake.declared if where == "subscriber") == [
        "test/motion/delta",
        "test/motion/odometry",
    ]
    for observer in kinds:
        observer.shutdown()
    assert sorted(fake.undeclared) == ["test/alive/*", "test/motion/delta", "test/motion/odometry"]


def _documented_kind() -> type[Observer]:
    """The example kind of docs/observers.md, as written there."""
    text = (ROOT / "docs" / "observers.md").read_text()
    source = re.search(r"```python\n(class HeartbeatObserver\(Observer\):.*?)```", text, re.S)
    assert source is not None, "docs/observers.md lost its example kind"
    namespace: dict[str, Any] = {"Observer": Observer}
    exec(source.group(1), namespace)
    kind: type[Observer] = namespace["HeartbeatObserver"]
    return kind


@pytest.mark.live
def test_the_documented_kind_hears_a_real_publisher_through_the_shared_session() -> None:
    kind = _documented_kind()
    model = robot_model()
    observer = kind(declaration("heartbeat", connection="MotionDelta", period_ms="2000", grace_ms="0"), model)
    endpoint = free_endpoint()
    hub = open_session(listen=[endpoint], role="stack")
    client = open_session(connect=[endpoint], role="stack")
    try:
        shared = SharedSubscriptions(client)
        observer.setup(shared, time.monotonic)
        assert observer.evaluate(time.monotonic()) == {"correct(MotionDelta)": None}
        publisher = hub.declare_publisher("test/motion/delta")
        deadline = time.monotonic() + 10
        while not observer.inbox and time.monotonic() < deadline:
            publisher.put(b"beat")
            time.sleep(0.05)
        assert observer.evaluate(time.monotonic()) == {"correct(MotionDelta)": True}
        assert shared.subscribed == ["test/motion/delta"]
        observer.shutdown()
        assert shared.subscribed == []
    finally:
        client.close()
        hub.close()
