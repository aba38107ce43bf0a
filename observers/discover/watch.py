"""Watching a plain Zenoh system: every key's samples, every liveliness token, every
announced call, for a given time.

One session, three declarations: a subscriber on ``**`` (every key outside the
verbatim ``@`` chunks: the admin space, ROS 2's ``@ros2_lv`` tokens and the call
traces are not data), a subscriber on ``**/@trace`` (the calls announced by their
callers, docs/observers.md), and a liveliness subscriber on ``**`` with its history
(the tokens alive when the watch starts, then each appearance and disappearance); one on
``@ros2_lv/**`` only counts ROS 2 graph tokens, to tell the user to give ``--ros2``.
Callbacks only record the arrival time (the Zenoh rule: no work in a callback); the
watch keeps at most :data:`MAX_KEYS` keys and :data:`MAX_ARRIVALS` arrivals of each.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable

import zenoh

from mbd.observers.session import TRACE_CHUNK

__all__ = ["MAX_KEYS", "MAX_ARRIVALS", "Watched", "watch"]

#: The most keys (data and traces together) one watch records.
MAX_KEYS = 10_000
#: The most arrival times kept per key (the latest ones).
MAX_ARRIVALS = 20_000


@dataclass
class Watched:
    """What a watch recorded: arrivals per data key and per call (by the queryable's
    key), the tokens alive at the end and those that vanished during the watch."""

    arrivals: dict[str, deque[float]] = field(default_factory=dict)
    calls: dict[str, deque[float]] = field(default_factory=dict)
    alive: set[str] = field(default_factory=set)
    vanished: set[str] = field(default_factory=set)
    dropped_keys: int = 0
    #: ROS 2 graph tokens (``@ros2_lv/**``) seen: the system is ROS 2 (``--ros2``).
    ros2_tokens: int = 0

    @property
    def empty(self) -> bool:
        return not self.arrivals and not self.calls and not self.alive and not self.vanished


def watch(
    session: Any, duration: float, *, clock: Callable[[], float] = time.monotonic, stop: threading.Event | None = None
) -> Watched:
    """Record what ``session`` sees for ``duration`` seconds (or until ``stop`` is set)."""
    seen = Watched()
    lock = threading.Lock()
    suffix = "/" + TRACE_CHUNK

    def record(table: dict[str, deque[float]], key: str, at: float) -> None:
        with lock:
            times = table.get(key)
            if times is None:
                if len(seen.arrivals) + len(seen.calls) >= MAX_KEYS:
                    seen.dropped_keys += 1
                    return
                times = table[key] = deque(maxlen=MAX_ARRIVALS)
            times.append(at)

    def on_data(sample: zenoh.Sample) -> None:
        record(seen.arrivals, str(sample.key_expr), clock())

    def on_trace(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        record(seen.calls, key[: -len(suffix)] if key.endswith(suffix) else key, clock())

    put = zenoh.SampleKind.PUT

    def on_token(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with lock:
            if sample.kind == put:
                seen.alive.add(key)
            else:
                seen.alive.discard(key)
                seen.vanished.add(key)

    def on_ros2(sample: zenoh.Sample) -> None:
        with lock:
            seen.ros2_tokens += 1

    declared = [
        session.liveliness().declare_subscriber("@ros2_lv/**", on_ros2, history=True),
        session.declare_subscriber("**", on_data),
        session.declare_subscriber(f"**{suffix}", on_trace),
        session.liveliness().declare_subscriber("**", on_token, history=True),
    ]
    try:
        (stop or threading.Event()).wait(duration)
    finally:
        for item in declared:
            try:
                item.undeclare()
            except Exception:
                pass
    with lock:
        seen.vanished -= seen.alive
        return Watched(
            {k: deque(v) for k, v in seen.arrivals.items()},
            {k: deque(v) for k, v in seen.calls.items()},
            set(seen.alive),
            set(seen.vanished),
            seen.dropped_keys,
            seen.ros2_tokens,
        )
