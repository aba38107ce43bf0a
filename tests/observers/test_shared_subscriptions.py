"""Observers of one key share one Zenoh subscriber: each sample reaches every one of them."""

from __future__ import annotations

import time
from typing import Any, Callable

import pytest

from mbd.observers.session import free_endpoint, open_session
from mbd.observers.shared import SharedSubscriptions


class FakeSession:
    """Records declarations (pure logic: the fan-out, not Zenoh)."""

    def __init__(self) -> None:
        self.declared: list[tuple[str, Callable[[Any], None]]] = []
        self.undeclared: list[str] = []

    def declare_subscriber(self, key, callback):
        self.declared.append((key, callback))
        session = self

        class Handle:
            def undeclare(self) -> None:
                session.undeclared.append(key)

        return Handle()

    def liveliness(self):
        return "liveliness of the wrapped session"


def test_two_observers_of_one_key_make_one_subscriber_and_both_get_each_sample():
    fake = FakeSession()
    shared = SharedSubscriptions(fake)
    got_a: list[Any] = []
    got_b: list[Any] = []
    got_c: list[Any] = []
    a = shared.declare_subscriber("robot/motion/delta", got_a.append)
    b = shared.declare_subscriber("robot/motion/delta", got_b.append)
    shared.declare_subscriber("robot/laser/scan", got_c.append)
    assert [key for key, _ in fake.declared] == ["robot/motion/delta", "robot/laser/scan"]
    deliver = fake.declared[0][1]
    deliver("s1")
    a.undeclare()
    deliver("s2")
    assert got_a == ["s1"] and got_b == ["s1", "s2"] and got_c == []
    assert fake.undeclared == []  # b still listens
    b.undeclare()
    b.undeclare()  # twice is harmless
    assert fake.undeclared == ["robot/motion/delta"] and shared.subscribed == ["robot/laser/scan"]
    assert shared.liveliness().upper() == "LIVELINESS OF THE WRAPPED SESSION"  # the rest is the session's
    assert shared.tried == ["robot/motion/delta", "robot/laser/scan"] and shared.arrivals == 2


@pytest.mark.live
def test_shared_subscribers_on_a_real_zenoh_session_each_receive_every_put():
    endpoint = free_endpoint()
    hub = open_session(listen=[endpoint], role="stack")
    client = open_session(connect=[endpoint], role="stack")
    try:
        shared = SharedSubscriptions(client)
        first, second = [], []
        shared.declare_subscriber("test/shared/key", lambda s: first.append(s.payload.to_bytes()))
        shared.declare_subscriber("test/shared/key", lambda s: second.append(s.payload.to_bytes()))
        publisher = hub.declare_publisher("test/shared/key")
        deadline = time.monotonic() + 10
        while len(second) < 3 and time.monotonic() < deadline:
            publisher.put(b"x")
            time.sleep(0.05)
        assert len(first) >= 3 and len(second) >= 3 and shared.subscribed == ["test/shared/key"]
    finally:
        client.close()
        hub.close()
