"""Stop requests: made from a signal handler without deadlock, and told to the loop at once."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import pytest

from mbd.supervision import EventKind, run_supervisor
from mbd.supervision.stop import SignalSafeEvent, StopRequest

from .test_loop_collaborators import ROBOT, Control, Source


def test_a_stop_request_calls_its_listeners_when_made_and_at_once_when_made_before() -> None:
    stop = StopRequest()
    heard: list[str] = []
    unlisten = stop.listen(lambda: heard.append("first"))
    stop.set()
    assert heard == ["first"] and stop.is_set()
    stop.listen(lambda: heard.append("late"))
    assert heard == ["first", "late"]
    unlisten()
    stop.set()
    assert heard == ["first", "late", "late"]


def test_an_event_set_while_its_own_thread_holds_its_lock_does_not_deadlock() -> None:
    # what a signal handler does when it interrupts the main thread inside the Event's own
    # ``with self._cond`` (a plain threading.Event would wait for itself forever here)
    def set_inside(event: threading.Event, done: threading.Event) -> None:
        with event._cond:  # type: ignore[attr-defined]
            event.set()
        done.set()

    safe, finished = SignalSafeEvent(), threading.Event()
    worker = threading.Thread(target=set_inside, args=(safe, finished), daemon=True)
    worker.start()
    assert finished.wait(30.0), "a SignalSafeEvent set under its own lock deadlocked"
    assert safe.wait(0)


def test_a_signal_handler_stops_a_waiting_main_thread() -> None:
    stop = StopRequest()
    previous = signal.signal(signal.SIGUSR1, lambda *_: stop.set())
    try:
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGUSR1)).start()
        assert stop.wait(30.0)  # the main thread waits on the event its handler sets
    finally:
        signal.signal(signal.SIGUSR1, previous)


def stopped_by(stop: threading.Event, tmp_path: Path) -> list[str]:
    """Run a supervisor of a healthy robot for up to 10 minutes; why it stopped."""
    log = run_supervisor(
        ROBOT,
        Source(fault_at=1000.0),
        Control(),
        events=tmp_path / "events.jsonl",
        stable=0.5,
        duration=600.0,  # the request, not the duration, ends it
        stop=stop,
    )
    return [e.reason for e in log.events(EventKind.STOPPED)]  # type: ignore[attr-defined]


@pytest.mark.timeout(120)
def test_a_stop_request_ends_the_supervisor_without_a_thread_that_polls_it(tmp_path: Path) -> None:
    stop = StopRequest()
    seen: set[str] = set()

    def stop_soon() -> None:
        seen.update(t.name for t in threading.enumerate())
        stop.set()

    threading.Timer(1.0, stop_soon).start()
    assert stopped_by(stop, tmp_path) == ["stop requested"]
    assert "mbd-stop-watch" not in seen


@pytest.mark.timeout(120)
def test_a_plain_event_still_ends_the_supervisor(tmp_path: Path) -> None:
    stop = threading.Event()
    threading.Timer(1.0, stop.set).start()
    assert stopped_by(stop, tmp_path) == ["stop requested"]
