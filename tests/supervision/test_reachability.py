"""The stack probe: silence past the grace is said once, an answer (even an error one) ends it."""

from __future__ import annotations

from typing import Any, cast

from mbd.errors import LauncherError, StackUnavailableError
from mbd.supervision.reachability import StackProbe


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_silence_past_the_grace_is_said_once_and_an_answer_ends_it() -> None:
    clock = Clock()
    said: list[tuple[bool, str, float]] = []
    answers: list[Any] = []

    def ask() -> None:
        outcome = answers.pop(0)
        if isinstance(outcome, BaseException):
            raise outcome

    probe = StackProbe(ask, grace=1.0, clock=clock, on_change=lambda *change: said.append(change))
    silence = StackUnavailableError("nobody answered robot/launcher/components within 1 s")
    for at, outcome in [(0.25, None), (0.5, silence), (1.0, silence), (1.5, silence), (2.0, silence), (3.0, silence)]:
        clock.now = at
        answers.append(outcome)
        probe.check()
        assert probe.fresh() == (at - 0.25 <= 1.0)
    assert [s[0] for s in said] == [False] and not probe.answering()
    clock.now = 3.5
    answers.append(LauncherError("launcher is busy"))  # an answer, though an error one
    probe.check()
    assert [s[0] for s in said] == [False, True] and probe.answering() and probe.fresh()
    assert said[1][2] == 3.25  # silent from the last answer (0.25 s) to this one


def test_any_failure_to_ask_is_silence() -> None:
    clock = Clock()
    said: list[bool] = []

    def ask() -> None:
        raise RuntimeError("the session is closed")

    probe = StackProbe(ask, grace=0.5, clock=clock, on_change=lambda answering, *_: said.append(answering))
    clock.now = 1.0
    probe.check()
    assert said == [False] and not probe.fresh()


class Probe:
    """A probe the test sets: ``fresh`` or not, and how many silences it counted."""

    def __init__(self) -> None:
        self.is_fresh = True
        self.silences = 0
        self.judge_within = 0.75

    def fresh(self, now: float | None = None, within: float | None = None) -> bool:
        return self.is_fresh

    def answering(self) -> bool:
        return self.is_fresh


def test_a_loop_that_slept_through_the_silence_still_holds_before_judging_again() -> None:
    """The loop may sleep (a source that wakes it on changes) from before the stack fell silent
    until after it answered again: the probe's count of silences tells it, and it holds."""
    from pathlib import Path

    import mbd
    from mbd.supervision import EventLog
    from mbd.supervision.loop import SupervisorLoop
    from mbd.supervision.supervisor import Phase, Supervisor

    from .test_unseen_observations import ATOMS, Change, Source

    robot = mbd.load_model(Path(__file__).resolve().parents[2] / "sam_models" / "robot.xml")
    source, probe = Source(), Probe()
    sup = Supervisor(robot, managed=frozenset(robot.components), settle_times=source.settle_times())
    loop = SupervisorLoop(sup, source, EventLog(), clock=lambda: 0.0, probe=cast(StackProbe, probe))

    def phase() -> Phase:  # read afresh: a step may have changed it
        return sup.phase

    source.pending = [Change(a, True) for a in ATOMS]
    loop.step(0.0)
    assert sup.phase is Phase.MONITORING
    probe.silences = 1  # silent and back again between two steps
    source.pending = [Change("correct(WorldState)", False)]  # stale from the silence
    loop.step(30.0)
    assert phase() is Phase.SETTLING and sup.values["correct(WorldState)"] is False  # held, the change kept
    source.pending = [Change("correct(WorldState)", True)]  # its service reconnected
    loop.step(30.5)
    loop.step(31.5)
    assert sup.phase is Phase.MONITORING
    assert not [e for e in loop.log.events() if e.KIND.value in ("diagnosis", "plan")]


def test_the_supervisor_stops_judging_before_the_probe_calls_the_stack_unavailable() -> None:
    now = [0.0]
    probe = StackProbe(lambda: None, grace=1.0, clock=lambda: now[0])
    probe.check()  # answered at 0
    now[0] = 0.8
    assert probe.answering() and probe.fresh()  # not yet unavailable: no event said
    assert not probe.fresh(within=probe.judge_within)  # but too old to judge a picture by
    probe.check()
    assert probe.fresh(within=probe.judge_within)


def test_a_stack_heard_from_on_its_own_is_not_asked_and_is_asked_again_once_quiet() -> None:
    clock = Clock()
    said: list[bool] = []
    asked: list[float] = []

    def ask() -> None:
        asked.append(clock.now)
        raise StackUnavailableError("nobody answered robot/launcher/components within 1 s")

    probe = StackProbe(ask, grace=1.0, quiet=0.6, clock=clock, on_change=lambda answering, *_: said.append(answering))
    assert probe.due()  # never heard from: ask
    for at in (0.5, 1.0, 1.5, 2.0):  # the launcher's counts every 0.5 s
        clock.now = at
        probe.heard()
        clock.now = at + 0.25
        assert not probe.due()
        assert probe.fresh(within=0.75)
    assert asked == [] and said == [] and probe.answering()
    clock.now = 2.6  # the counts stopped (a stalled hub): a question is due, and goes unanswered
    assert probe.due()
    probe.check()
    assert probe.answering() and said == []  # silent 0.6 s only
    clock.now = 3.1
    probe.check()
    assert not probe.answering() and said == [False] and probe.silences == 1
    clock.now = 3.3  # the hub resumes: its first sample is the stack back
    probe.heard()
    assert said == [False, True] and probe.answering() and probe.fresh() and not probe.due()
    assert probe.asked == 2


def test_the_probe_thread_asks_nothing_while_the_stack_speaks_and_asks_when_it_stops() -> None:
    import threading
    import time

    asked = threading.Event()
    probe = StackProbe(lambda: asked.set(), period=0.02, grace=1.0, quiet=0.2)
    probe.heard()
    probe.start()
    try:
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            probe.heard()
            time.sleep(0.02)
        assert probe.asked == 0 and not asked.is_set()
        assert asked.wait(5.0)  # quiet for 0.2 s: asked
    finally:
        probe.close()
