"""Samples fetched at the tick keep their arrival times and their order (observers/pumped.py)."""

from __future__ import annotations

import datetime
import time
from collections import deque
from typing import Any

from mbd.observers.monitor import Monitor
from mbd.observers.periodic import EveryPeriod
from mbd.observers.pumped import PumpClock, PumpedSession

from .observer_helpers import declaration, robot_model


class Stamp:
    def __init__(self, wall: float) -> None:
        self.wall = wall

    def get_time(self) -> datetime.datetime:
        return datetime.datetime.fromtimestamp(self.wall, tz=datetime.timezone.utc)

    def get_time_as_ntp64(self) -> Ntp64:
        return Ntp64(self.wall)


class Ntp64:
    """Zenoh's NTP64 time: seconds since the Unix epoch (uhlc's), as a float by ``as_secs_f64``."""

    def __init__(self, wall: float) -> None:
        self.wall = wall

    def as_secs_f64(self) -> float:
        return self.wall


class Sample:
    def __init__(self, payload: bytes, wall: float | None) -> None:
        self.payload = _Payload(payload)
        self.timestamp = None if wall is None else Stamp(wall)


class _Payload:
    def __init__(self, data: bytes) -> None:
        self.data = data

    def __len__(self) -> int:
        return len(self.data)

    def to_bytes(self) -> bytes:
        return self.data


class Ring:
    def __init__(self) -> None:
        self.queue: deque[Sample] = deque()
        self.undeclared = False

    def try_recv(self) -> Sample | None:
        return self.queue.popleft() if self.queue else None

    def undeclare(self) -> None:
        self.undeclared = True


class Session:
    def __init__(self) -> None:
        self.rings: dict[str, Ring] = {}

    def declare_subscriber(self, key: str, handler: Any) -> Ring:
        assert handler == "ring"
        self.rings[key] = Ring()
        return self.rings[key]


def test_pumped_samples_reach_the_observers_with_their_router_stamps_in_arrival_order() -> None:
    session = Session()
    clock = PumpClock()
    pumped = PumpedSession(session, clock, ring=lambda size: "ring")
    seen: list[tuple[str, float]] = []
    pumped.declare_subscriber("a", lambda s: seen.append(("a", clock())))
    pumped.declare_subscriber("b", lambda s: seen.append(("b", clock())))
    offset = time.time() - time.monotonic()
    now = time.monotonic()
    session.rings["a"].queue.extend([Sample(b"1", now - 0.30 + offset), Sample(b"2", now - 0.10 + offset)])
    session.rings["b"].queue.extend([Sample(b"3", now - 0.20 + offset), Sample(b"4", None)])
    assert pumped.pump() == 4
    assert [k for k, _ in seen] == ["a", "b", "a", "b"]  # one order across keys: by arrival
    assert abs(seen[0][1] - (now - 0.30)) < 0.01 and abs(seen[2][1] - (now - 0.10)) < 0.01
    assert seen[3][1] >= now  # no stamp: arrived at the pump
    assert abs(clock() - time.monotonic()) < 0.01  # outside a hand-over: the clock itself


def test_a_periodic_observer_on_a_pumped_session_sees_a_stop_at_the_same_time_as_with_callbacks() -> None:
    session = Session()
    clock = PumpClock()
    model = robot_model(declaration("periodic", connection="MotionDelta", period_ms="100", grace_ms="0"))
    monitor = Monitor(model, clock=clock, tick=0.05)
    pumped = PumpedSession(session, clock, ring=lambda size: "ring")
    monitor.setup(pumped)
    offset = time.time() - time.monotonic()
    last = time.monotonic()
    session.rings["test/motion/delta"].queue.append(Sample(b"{}", last + offset))
    time.sleep(0.06)  # the pump comes 60 ms after the sample arrived
    pumped.pump()
    monitor.step(time.monotonic())
    assert monitor.values["correct(MotionDelta)"] is True
    observer = monitor.observers[0]
    assert isinstance(observer, EveryPeriod) and observer.last_at is not None
    assert abs(observer.last_at - last) < 0.01  # the arrival time, not the pump's
    assert observer.next_change(time.monotonic()) <= last + 0.1 + 1e-6  # false 100 ms after the sample
    handle = list(session.rings.values())[0]
    monitor.shutdown()
    assert handle.undeclared
