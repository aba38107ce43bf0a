"""The stack probe on a real stack: the launcher's process counts (``robot/launcher/processes``,
twice a second through the hub) answer for it, so the launcher is not asked four times a second;
a stalled hub silences them, and the probe asks, calls the stack unavailable and hears it back."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.keys import PROCESSES_KEY
from mbd.robot.launcher.stack import Stack
from mbd.robot.transport import open_client
from mbd.supervision.reachability import StackProbe

from .running_stack import running_stack
from .waiting import wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def stack(tmp_path: Path) -> Iterator[Stack]:
    with running_stack(tmp_path) as running:
        yield running


@pytest.mark.timeout(240)
def test_the_launchers_counts_answer_for_the_stack_until_a_stalled_hub_silences_them(stack: Stack) -> None:
    session = open_client(stack.endpoint, role="supervisor")
    said: list[tuple[bool, float]] = []
    questions = ZenohProcessControl(session, prefix="robot/launcher", timeout=1.0).components
    probe = StackProbe(questions, on_change=lambda answering, _detail, silent: said.append((answering, silent)))
    heard = threading.Event()

    def on_counts(sample: object) -> None:
        probe.heard()
        heard.set()

    subscriber = session.declare_subscriber(PROCESSES_KEY, on_counts)
    try:
        assert heard.wait(10.0), "the launcher published no counts for a subscriber"
        probe.start()
        time.sleep(4.0)
        asked_while_speaking = probe.asked
        assert asked_while_speaking <= 1, asked_while_speaking  # four times a second without the counts: 16
        assert probe.answering() and probe.fresh(within=probe.judge_within) and said == []

        assert stack.router is not None and stack.router.process is not None
        hub = stack.router.process.pid
        os.kill(hub, signal.SIGSTOP)
        try:
            wait_for(lambda: said and not said[-1][0], 10, "the stack unavailable while its hub is stopped")
            assert probe.asked > asked_while_speaking  # the counts stopped: the probe asked
            assert not probe.fresh(within=probe.judge_within)
        finally:
            os.kill(hub, signal.SIGCONT)
        wait_for(lambda: said[-1][0], 20, "the stack back once its hub runs again")
        assert [answering for answering, _ in said] == [False, True]
        assert probe.silences == 1
    finally:
        probe.close()
        subscriber.undeclare()
        session.close()
