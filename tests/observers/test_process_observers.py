"""Process, resources and liveliness observers on a fake clock."""

from __future__ import annotations

import json
import os
import re

import pytest

from mbd.errors import ModelError
from mbd.observers.liveliness import HISTORY_WAIT, LivelinessObserver
from mbd.observers.processes import ProcessObserver, launch_pattern
from mbd.observers.resources import ResourceSample, ResourcesObserver
from mbd.repair.launch import command_pattern
from mbd.testing import MockClock

from .observer_helpers import declaration, robot_model


class ScriptedProcesses(ProcessObserver):
    """A process observer whose scans return what the test says (pure logic only)."""

    script: list[list[int]] = []

    def scan(self) -> list[int]:
        self.scans = getattr(self, "scans", 0) + 1
        return self.script.pop(0)


def test_the_launch_command_gives_the_pattern_of_a_components_processes() -> None:
    assert launch_pattern(robot_model(), "MO") == command_pattern(("python", "-m", "mbd.robot.services.mo"))
    assert launch_pattern(robot_model(), "CAN") is None
    assert re.search(command_pattern(("/bin/sleep", "30")), "sleep 30")
    assert not re.search(command_pattern(("/bin/sleep", "30")), "sleep 300")
    assert re.search(command_pattern(("/opt/bin/worker",)), "/usr/local/bin/worker --fast")
    pattern = re.compile(command_pattern(("python", "-m", "mbd.robot.services.mo")))
    assert pattern.search("/usr/bin/python3 -m mbd.robot.services.mo --connect tcp/127.0.0.1:7447")
    assert pattern.search("python -m mbd.robot.services.mo")
    assert not pattern.search("python -m mbd.robot.services.motion")
    assert not pattern.search("python -m mbd.robot.services.be")


def test_processes_observer_reports_incorrect_when_a_process_is_missing() -> None:
    clock = MockClock(100.0)
    observer = ScriptedProcesses(declaration("processes", component="BE", period_ms="500", grace_ms="0"), robot_model())
    assert observer.count == 2  # from the component's processes attribute
    assert observer.atoms == ("correct_processes(BE)",)
    observer.script = [[10, 11], [10], [10, 12]]
    observer.setup(None, clock)
    assert observer.evaluate(clock.now) == {"correct_processes(BE)": True}
    assert observer.evaluate(clock.advance(0.499)) == {"correct_processes(BE)": True}  # no scan
    assert observer.scans == 1
    assert observer.evaluate(clock.advance(0.001)) == {"correct_processes(BE)": False}
    assert observer.evaluate(clock.advance(0.5)) == {"correct_processes(BE)": True}


def test_processes_observer_debounce_counts_scans_not_evaluations() -> None:
    clock = MockClock(100.0)
    observer = ScriptedProcesses(
        declaration("processes", component="MO", count="1", period_ms="125", debounce="2", grace_ms="0"),
        robot_model(),
    )
    observer.script = [[1], [1], [], [1], [], []]
    observer.setup(None, clock)
    atom = "correct_processes(MO)"
    assert observer.evaluate(clock.now) == {atom: None}
    for _ in range(3):  # evaluations between scans do not count
        assert observer.evaluate(clock.advance(1 / 32)) == {atom: None}
    assert observer.evaluate(clock.advance(1 / 32)) == {atom: True}  # second scan
    assert observer.evaluate(clock.advance(0.125)) == {atom: True}  # one miss
    assert observer.evaluate(clock.advance(0.125)) == {atom: True}
    assert observer.evaluate(clock.advance(0.125)) == {atom: True}
    assert observer.evaluate(clock.advance(0.125)) == {atom: False}  # two misses in a row


def test_processes_observer_rejects_a_bad_pattern_and_unknown_component() -> None:
    with pytest.raises(ModelError, match="not a regular expression"):
        ProcessObserver(declaration("processes", component="MO", pattern="(("), robot_model())
    with pytest.raises(ModelError, match="names no component"):
        ProcessObserver(declaration("processes", component="XX"), robot_model())


class ScriptedResources(ResourcesObserver):
    samples: list[ResourceSample] = []

    def measure(self, now: float) -> ResourceSample:
        return self.samples.pop(0)


def test_resources_observer_reports_incorrect_when_a_bound_is_exceeded() -> None:
    clock = MockClock(100.0)
    observer = ScriptedResources(
        declaration("resources", component="MO", cpu_percent="50", memory_mb="100", grace_ms="0"),
        robot_model(),
    )
    observer.samples = [
        ResourceSample(None, 40.0, 1),  # first sample: no CPU interval yet
        ResourceSample(20.0, 40.0, 1),
        ResourceSample(90.0, 40.0, 1),
        ResourceSample(20.0, 140.0, 1),
        ResourceSample(None, 0.0, 0),  # no process: that is the processes observer's call
    ]
    observer.setup(None, clock)
    atom = "correct_processes(MO)"
    assert observer.evaluate(clock.now) == {atom: None}
    assert observer.evaluate(clock.advance(1.0)) == {atom: True}
    assert observer.evaluate(clock.advance(1.0)) == {atom: False}
    assert observer.evaluate(clock.advance(1.0)) == {atom: False}
    assert observer.evaluate(clock.advance(1.0)) == {atom: None}


def test_resources_observer_needs_a_bound() -> None:
    with pytest.raises(ModelError, match="cpu-percent or memory-mb"):
        ResourcesObserver(declaration("resources", component="MO"), robot_model())


def test_liveliness_observer_follows_tokens() -> None:
    clock = MockClock(100.0)
    observer = LivelinessObserver(
        declaration("liveliness", component="MO", token="test/alive/*", grace_ms="0"), robot_model()
    )
    observer.setup(None, clock)
    atom = "correct_processes(MO)"
    assert observer.evaluate(clock.now) == {atom: None}
    observer.notify("alive", "test/alive/MO")
    observer.notify("alive", "test/alive/MO2")
    assert observer.evaluate(clock.advance(0.01)) == {atom: True}
    observer.notify("gone", "test/alive/MO")
    assert observer.evaluate(clock.advance(0.01)) == {atom: True}  # one token is left
    observer.notify("gone", "test/alive/MO2")
    assert observer.evaluate(clock.advance(0.01)) == {atom: False}


def test_liveliness_observer_without_any_token_turns_false_after_the_history_wait() -> None:
    clock = MockClock(100.0)
    observer = LivelinessObserver(
        declaration("liveliness", connection="MotionDelta", token="test/alive/MO", grace_ms="0"),
        robot_model(),
    )
    observer.setup(None, clock)
    start = clock.now
    assert observer.atoms == ("correct(MotionDelta)",)
    assert observer.evaluate(start + HISTORY_WAIT / 2) == {"correct(MotionDelta)": None}
    assert observer.evaluate(start + HISTORY_WAIT) == {"correct(MotionDelta)": False}


def test_liveliness_observer_needs_exactly_one_of_component_and_connection() -> None:
    with pytest.raises(ModelError, match="exactly one"):
        LivelinessObserver(declaration("liveliness", token="a/b"), robot_model())
    with pytest.raises(ModelError, match="exactly one"):
        LivelinessObserver(
            declaration("liveliness", token="a/b", component="MO", connection="MotionDelta"),
            robot_model(),
        )


def test_processes_observer_of_a_remote_stack_reads_the_launchers_published_counts() -> None:
    clock = MockClock()
    observer = ProcessObserver(
        declaration("processes", component="BE", period_ms="500", grace_ms="0", status_key="robot/launcher/processes"),
        robot_model(),
    )
    atom = "correct_processes(BE)"

    def status(processes: int) -> bytes:
        return json.dumps({"at": 0, "components": {"BE": {"state": "running", "processes": processes}}}).encode()

    observer.setup(None, clock)
    assert observer.evaluate(clock.now) == {atom: None}  # nothing published yet: unknown
    observer.notify("status", status(2))
    assert observer.evaluate(clock.advance(0.5)) == {atom: True}
    observer.notify("status", status(1))
    assert observer.evaluate(clock.advance(0.5)) == {atom: False}
    observer.notify("status", b"{not json")  # a malformed status is no reading
    observer.notify("status", json.dumps({"components": {}}).encode())
    assert observer.evaluate(clock.advance(0.5)) == {atom: False}
    observer.notify("status", status(2))
    assert observer.evaluate(clock.advance(0.5)) == {atom: True}
    assert observer.evaluate(clock.advance(5.0)) == {atom: True}  # a late status is still a reading
    assert observer.evaluate(clock.advance(1.5)) == {atom: None}  # the launcher went quiet: stale
    assert observer.running == []  # the local process table was never read


def test_a_published_count_is_read_when_it_arrives_not_a_period_later() -> None:
    clock = MockClock()
    observer = ProcessObserver(
        declaration("processes", component="BE", period_ms="500", grace_ms="0", status_key="robot/launcher/processes"),
        robot_model(),
    )
    atom = "correct_processes(BE)"

    def status(processes: int) -> bytes:
        return json.dumps({"at": 0, "components": {"BE": {"state": "running", "processes": processes}}}).encode()

    observer.setup(None, clock)
    observer.notify("status", status(2))
    assert observer.evaluate(clock.now) == {atom: True}
    observer.notify("status", status(1))  # 50 ms later, well within the observer's period
    assert observer.evaluate(clock.advance(0.05)) == {atom: False}
    assert observer.evaluate(clock.advance(0.05)) == {atom: False}  # no new count: the reading stands
    other = ProcessObserver(
        declaration("processes", component="MO", period_ms="500", grace_ms="0", status_key="robot/launcher/processes"),
        robot_model(),
    )
    other.setup(None, clock)
    both = json.dumps({"at": 0, "components": {"BE": {"processes": 2}, "MO": {"processes": 0}}}).encode()
    observer.notify("status", both)
    other.notify("status", both)  # one sample, decoded once, read by both
    assert observer.evaluate(clock.advance(0.05)) == {atom: True}
    assert other.evaluate(clock.now) == {"correct_processes(MO)": False}


def test_a_process_whose_environment_cannot_be_read_is_remembered_not_read_again(monkeypatch) -> None:
    import psutil

    from mbd.observers.processes import ProcessTable

    reads: list[int] = []
    environ = psutil.Process.environ

    def kernel_thread_like(self):
        reads.append(self.pid)
        if self.pid == pid:
            raise psutil.NoSuchProcess(self.pid)  # what a kernel thread's /proc/PID/environ gives
        return environ(self)

    table = ProcessTable(max_age=0.0, young=0.0)
    pid = next(p for p in psutil.pids() if p not in (1, os.getpid()) and p in {q.pid for q in psutil.process_iter()})
    monkeypatch.setattr(psutil.Process, "environ", kernel_thread_like)
    first = table.snapshot()
    assert any(info.pid == pid and info.stack is None for info in first)
    reads.clear()
    table.snapshot()
    assert pid not in reads  # remembered: not read again at the next scan
