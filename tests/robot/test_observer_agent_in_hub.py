"""The stack's hub hosts the model's observers: a supervisor's ``robot-stack`` source attaches to them.

A real stack (hub, simulator, services), a supervisor-side session, the agent's changes next
to a monitor of the same observers in this process (``robot-stack-here``), and WM killed.
"""

from __future__ import annotations

import os
import signal
import time
from typing import Any

import pytest

from mbd.models.reader import load_model
from mbd.observers.agent_source import AgentSource
from mbd.observers.monitor import Monitor
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.predictions import open_stack_monitor, open_stack_monitor_here
from mbd.robot.transport import open_client

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def step_until(sources: list[Any], done: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for source in sources:
            source.step(time.monotonic())
        if done():
            return True
        time.sleep(0.05)
    return False


def test_the_hub_s_agent_and_a_monitor_here_see_the_same_picture_of_a_killed_service(stack: Stack) -> None:
    model = load_model(DEFAULT_MODEL)
    session = open_client(stack.endpoint)
    agent = open_stack_monitor(model, session, endpoint=stack.endpoint, tick=0.05)
    here = open_stack_monitor_here(model, session, endpoint=stack.endpoint, tick=0.05)
    try:
        assert isinstance(agent, AgentSource) and isinstance(here, Monitor)
        assert list(agent.values) == here.atoms  # the same atoms in the same order
        assert set(agent.settle_times()) == set(here.settle_times())
        software = [a for a in here.atoms if a.startswith("correct")]

        def all_true() -> bool:
            return all(agent.values[a] is True and here.values[a] is True for a in software)

        assert step_until([agent, here], all_true, 60), (agent.values, here.values)
        assert stack.control is not None
        for pid in stack.control.status("WM").pids:
            os.kill(pid, signal.SIGKILL)

        def both_see_it() -> bool:
            return all(
                s.values["correct_processes(WM)"] is False and s.values["correct(WorldState)"] is False
                for s in (agent, here)
            )

        assert step_until([agent, here], both_see_it, 30), (agent.values, here.values)
        time.sleep(1.5)  # every observer had its settle time: the pictures agree
        agent.step()
        here.step()
        assert {a: agent.values[a] for a in software} == {a: here.values[a] for a in software}
    finally:
        agent.shutdown()
        here.shutdown()
        session.close()


def test_a_stack_without_the_agent_is_observed_in_the_supervisor_s_process(tmp_path: Any) -> None:
    from mbd.observers.session import free_endpoint

    bare = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs", observer_agent=False)
    bare.start()
    try:
        session = open_client(bare.endpoint)
        source = open_stack_monitor(load_model(DEFAULT_MODEL), session, endpoint=bare.endpoint, tick=0.05)
        try:
            assert isinstance(source, Monitor)
        finally:
            source.shutdown()
            session.close()
    finally:
        bare.stop()
