"""Process observers count the processes of their own stack: real processes of two stacks on one host."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.observers.monitor import Monitor
from mbd.observers.processes import ProcessInfo, ProcessObserver, ProcessTable, StackScope
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group
from mbd.repair.stack import STACK_ID_ENV, StackIdentity, new_identity
from mbd.testing import MockClock
from tests.budget import examples

from .observer_helpers import declaration, robot_model

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

_SLEEPER = "import sys, time; time.sleep(120)"
# a launcher of one worker that is not marked: the worker is the launcher's descendant only
_LAUNCHER = (
    "import subprocess, sys, time; "
    "p = subprocess.Popen([sys.executable, '-c', sys.argv[1], sys.argv[2]], env={'PATH': '/usr/bin:/bin'}); "
    "p.wait()"
)


@pytest.fixture
def processes() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for process in started:
        stop_process_group(process, 2)


def _start(started: list[subprocess.Popen[bytes]], argv: list[str], stack: str | None) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if k != STACK_ID_ENV}
    if stack is not None:
        env[STACK_ID_ENV] = stack
    process = popen_dying_with_parent(argv, env=env, start_new_session=True)
    started.append(process)
    return process


def _counted(observer: ProcessObserver, expected: int, timeout: float = 30.0) -> list[int]:
    """The observer's scan once it found ``expected`` processes (processes take a moment to exec)."""
    deadline = time.monotonic() + timeout
    while True:
        found = observer.scan()
        if len(found) == expected or time.monotonic() > deadline:
            return found
        time.sleep(0.1)


def test_two_stacks_on_one_host_each_count_only_their_own_processes(processes: list[subprocess.Popen[bytes]]) -> None:
    token = f"stack-scope-{uuid.uuid4().hex}"
    a, b = new_identity(), new_identity()
    ours = [_start(processes, [sys.executable, "-c", _SLEEPER, token], a.stack_id) for _ in range(2)]
    theirs = _start(processes, [sys.executable, "-c", _SLEEPER, token], b.stack_id)
    # MO is launched by the model: within a scope only the stack's processes count
    model = robot_model(declaration("processes", component="MO", pattern=token, count="2"))
    observer_a = ProcessObserver(model.observers[0], model)
    observer_b = ProcessObserver(model.observers[0], model)
    host_wide = ProcessObserver(model.observers[0], model)
    observer_a.use_stack(StackScope.of(StackIdentity(a.stack_id, pid=0, host=a.host)))
    observer_b.use_stack(StackScope.of(StackIdentity(b.stack_id, pid=0, host=b.host)))
    assert sorted(_counted(observer_a, 2)) == sorted(p.pid for p in ours)
    assert _counted(observer_b, 1) == [theirs.pid]
    assert len(_counted(host_wide, 3)) == 3  # without a scope: every match on the host, as before
    assert host_wide.matcher.ambiguous is not None and "2 stacks" in host_wide.matcher.ambiguous
    assert observer_a.matcher.ambiguous is None
    # one of ours dies: our count drops, theirs does not change
    stop_process_group(ours[0], 2)
    assert _counted(observer_a, 1) == [ours[1].pid]
    assert _counted(observer_b, 1) == [theirs.pid]


def test_descendants_of_the_launcher_are_the_stacks_own_without_a_marker(
    processes: list[subprocess.Popen[bytes]],
) -> None:
    token = f"stack-tree-{uuid.uuid4().hex}"
    launcher = _start(processes, [sys.executable, "-c", _LAUNCHER, _SLEEPER, token], None)
    _start(processes, [sys.executable, "-c", _SLEEPER, token], None)  # the same command line, started by nobody
    model = robot_model(declaration("processes", component="MO", pattern=token, count="1"))
    observer = ProcessObserver(model.observers[0], model)
    observer.use_stack(StackScope("not-this-one", frozenset({launcher.pid})))
    found = _counted(observer, 1)
    assert len(found) == 1
    import psutil

    assert psutil.Process(found[0]).ppid() == launcher.pid


def test_a_component_no_launcher_starts_is_matched_by_command_line_and_two_matches_are_ambiguous(
    processes: list[subprocess.Popen[bytes]], caplog: pytest.LogCaptureFixture
) -> None:
    token = f"stack-user-{uuid.uuid4().hex}"
    other = new_identity()
    # CAN has no <launch> in the model: a user started it by hand, twice (two sessions),
    # and another stack's launcher started a third that is never ours
    for _ in range(2):
        _start(processes, [sys.executable, "-c", _SLEEPER, token], None)
    _start(processes, [sys.executable, "-c", _SLEEPER, token], other.stack_id)
    model = robot_model(
        declaration("processes", component="CAN", pattern=token, count="1", period_ms="10", grace_ms="0")
    )
    ours = new_identity()
    monitor = Monitor(model, clock=MockClock(0.0), scope=StackScope(ours.stack_id, frozenset({os.getpid()})))
    observer = monitor.observers[0]
    assert isinstance(observer, ProcessObserver)
    with caplog.at_level(logging.WARNING, logger="mbd.observers.processes"):
        assert len(_counted(observer, 2)) == 2  # the other stack's process left out
        observer.scan()
    assert observer.matcher.ambiguous is not None
    said = [r.getMessage() for r in caplog.records if "ambiguous" in r.getMessage()]
    assert len(said) == 1 and "CAN" in said[0] and "2 stacks or sessions" in said[0]


# -- ownership against a brute force on random process trees -------------------------------


@st.composite
def _trees(draw: st.DrawFn) -> tuple[list[ProcessInfo], frozenset[int], str]:
    size = draw(st.integers(1, 40))
    pids = list(range(2, size + 2))
    infos = []
    for index, pid in enumerate(pids):
        parent = draw(st.sampled_from([1] + pids[:index])) if index else 1  # parents come before their children
        infos.append(ProcessInfo(pid, "p", "p", parent, pid, draw(st.sampled_from([None, "s1", "s2"]))))
    roots = frozenset(draw(st.sets(st.sampled_from(pids), max_size=3)))
    return infos, roots, draw(st.sampled_from(["s1", "s2"]))


@given(_trees())
@settings(max_examples=examples(200), deadline=None)
def test_ownership_is_the_marker_or_without_one_a_launcher_among_the_ancestors(
    tree: tuple[list[ProcessInfo], frozenset[int], str],
) -> None:
    infos, roots, stack = tree
    parents = ProcessTable().parents(infos)
    scope = StackScope(stack, roots)
    for info in infos:
        ancestors = set()
        pid = info.ppid
        while pid in parents:
            ancestors.add(pid)
            pid = parents[pid]
        expected = info.stack == stack if info.stack is not None else bool(ancestors & roots)
        assert scope.owns(info, parents) is expected


def test_validate_says_the_count_of_a_component_no_launcher_starts_is_ambiguous_when_two_stacks_match(
    processes: list[subprocess.Popen[bytes]], tmp_path: Path
) -> None:
    token = f"stack-validate-{uuid.uuid4().hex}"
    model = tmp_path / "model.xml"
    model.write_text(
        '<model name="one" format="1">\n  <component name="w" processes="1"/>\n'
        f'  <observer kind="processes" component="w" pattern="{token}"/>\n</model>\n'
    )
    validate = [sys.executable, "-m", "mbd", "validate", str(model)]
    _start(processes, [sys.executable, "-c", _SLEEPER, token], None)
    time.sleep(0.5)
    alone = subprocess.run(validate, capture_output=True, text=True, timeout=120)
    assert alone.returncode == 0 and "ambiguous" not in alone.stderr, alone.stderr
    _start(processes, [sys.executable, "-c", _SLEEPER, token], new_identity().stack_id)
    time.sleep(0.5)
    two = subprocess.run(validate, capture_output=True, text=True, timeout=120)
    assert two.returncode == 0, two.stderr
    (line,) = [row for row in two.stderr.splitlines() if "ambiguous" in row]
    assert f"{model}:3" in line and "w" in line


def test_a_stack_on_another_host_is_counted_from_its_launchers_published_table() -> None:
    model = robot_model(declaration("processes", component="MO"))
    observer = ProcessObserver(model.observers[0], model)
    elsewhere = StackIdentity("abc123", pid=4711, host="another-host-" + uuid.uuid4().hex)
    observer.use_stack(StackScope.of(elsewhere, "robot/launcher"))
    assert observer.status_key == "robot/launcher/processes"
    pinned = ProcessObserver(declaration("processes", component="MO", status_key="mine/processes"), model)
    pinned.use_stack(StackScope.of(elsewhere))
    assert pinned.status_key == "mine/processes"  # the model's own key wins
