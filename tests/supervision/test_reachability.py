"""The stack probe: silence past the grace is said once, an answer (even an error one) ends it."""

from __future__ import annotations

from typing import Any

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
