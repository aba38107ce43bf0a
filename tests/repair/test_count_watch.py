"""CountWatch with real child processes: counts re-read only on a change, an end told at once."""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path
from typing import Sequence

import pytest

from mbd.repair import LaunchSpec, LocalProcessControl, Readiness
from mbd.repair.count_watch import CountWatch
from mbd.repair.process_control import ComponentStatus
from tests.supervision.waiting import wait_for

from . import children
from .helpers import script

pytestmark = pytest.mark.live  # every test here starts processes

# Forks one more sleeper for each file argv[1] + ".N" that appears, then renames it to ".N.done"
# (a restarted forker does not fork again for the requests already served).
FORKS_ON_REQUEST = """
import glob, os, subprocess, sys, time
base = sys.argv[1]
while True:
    for request in sorted(p for p in glob.glob(glob.escape(base) + ".*") if not p.endswith(".done")):
        subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
        os.replace(request, request + ".done")
    time.sleep(0.02)
"""


def ended(pid: int) -> bool:
    """The process is gone or a zombie (a SIGKILL has taken effect)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            return handle.read().rsplit(b")", 1)[1].split()[0] in (b"Z", b"X")
    except OSError:
        return True


def sleeper(tmp_path: Path, name: str) -> LaunchSpec:
    return LaunchSpec(name, script(tmp_path, name, children.SLEEPER), ready=Readiness.alive(0.05), stop_timeout=0.5)


def started(*specs: LaunchSpec) -> LocalProcessControl:
    control = LocalProcessControl(list(specs))
    for spec in specs:
        control.start(spec.component)
        assert control.wait_ready(spec.component, 10.0)
    return control


def counts(statuses: Sequence[ComponentStatus]) -> list[tuple[str, str, tuple[int, ...]]]:
    return [(s.component, str(s.state), s.pids) for s in statuses]


class FixedListing:
    """A /proc listing that changes only when the test says so."""

    def __init__(self) -> None:
        self.names = os.listdir("/proc")

    def __call__(self) -> list[str]:
        return self.names

    def refresh(self) -> None:
        self.names = os.listdir("/proc")


def test_counts_are_reused_while_no_process_ends_or_starts_and_the_control_does_nothing(tmp_path):
    control = started(sleeper(tmp_path, "A"), sleeper(tmp_path, "B"))
    listing = FixedListing()
    watch = CountWatch(control, listing=listing)
    try:
        first = watch.statuses()
        for _ in range(10):
            assert counts(watch.statuses()) == counts(first)
        assert (watch.passes, watch.calls) == (1, 11)
        assert counts(first) == counts(control.statuses())
    finally:
        watch.close()
        control.close()


def test_a_killed_component_ends_the_wait_and_is_counted_at_once(tmp_path):
    control = started(sleeper(tmp_path, "A"), sleeper(tmp_path, "B"))
    watch = CountWatch(control, listing=FixedListing())  # the listing alone would not tell
    try:
        before = {s.component: s for s in watch.statuses()}
        assert len(before["A"].pids) == 1
        os.kill(before["A"].pids[0], signal.SIGKILL)
        assert watch.wait(30.0)  # ended by the pidfd, not by the timeout
        after = {s.component: s for s in watch.statuses()}
        assert after["A"].pids == () and str(after["A"].state) == "exited"
        assert after["B"].pids == before["B"].pids
        assert watch.passes == 2
        # told once: until something else happens, the next wait is the timeout's
        assert not watch.wait(0.2)
    finally:
        watch.close()
        control.close()


def test_a_process_a_component_forks_later_is_counted(tmp_path):
    trigger = tmp_path / "fork"
    spec = LaunchSpec(
        "A", script(tmp_path, "A", FORKS_ON_REQUEST) + (str(trigger),), ready=Readiness.alive(0.05), stop_timeout=0.5
    )
    control = started(spec)
    watch = CountWatch(control)  # the real listing of /proc
    try:
        assert len(watch.statuses()[0].pids) == 1
        Path(f"{trigger}.1").write_text("")
        deadline = time.monotonic() + 30
        while len(watch.statuses()[0].pids) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(watch.statuses()[0].pids) == 2
        assert counts(watch.statuses()) == counts(control.statuses())
    finally:
        watch.close()
        control.close()


def test_what_the_control_does_is_counted_at_the_next_call(tmp_path):
    control = started(sleeper(tmp_path, "A"), sleeper(tmp_path, "B"))
    listing = FixedListing()
    watch = CountWatch(control, listing=listing)
    try:
        watch.statuses()
        control.stop("A")
        assert counts(watch.statuses())[0] == ("A", "stopped", ())
        passes = watch.passes
        control.mark_failed("B", "given up")
        assert counts(watch.statuses()) == counts(control.statuses()) and watch.passes == passes + 1
        control.start("A")
        assert str(watch.statuses()[0].state) == "starting"  # and read again while it starts
        assert control.wait_ready("A", 10.0)
        listing.refresh()
        assert str(watch.statuses()[0].state) == "running"
    finally:
        watch.close()
        control.close()


def test_without_pidfds_every_call_is_a_pass(tmp_path, monkeypatch):
    monkeypatch.delattr(os, "pidfd_open", raising=False)
    control = started(sleeper(tmp_path, "A"))
    watch = CountWatch(control, listing=FixedListing())
    try:
        pid = watch.statuses()[0].pids[0]
        watch.statuses()
        assert watch.passes == 2
        os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + 30
        while watch.statuses()[0].pids and time.monotonic() < deadline:
            time.sleep(0.02)
        assert watch.statuses()[0].pids == ()
    finally:
        watch.close()
        control.close()


def test_a_wake_ends_the_wait(tmp_path):
    control = started(sleeper(tmp_path, "A"))
    watch = CountWatch(control)
    try:
        watch.statuses()
        watch.wake()
        started_at = time.monotonic()
        assert not watch.wait(30.0)  # woken, no process ended
        assert time.monotonic() - started_at < 30.0
    finally:
        watch.close()
        control.close()


def test_the_watch_counts_as_a_full_pass_does_through_random_kills_forks_stops_and_starts(tmp_path):
    # the independent answer: a full pass of the control after every step
    rng = random.Random(7)
    trigger = tmp_path / "fork"
    forker = LaunchSpec(
        "F", script(tmp_path, "F", FORKS_ON_REQUEST) + (str(trigger),), ready=Readiness.alive(0.05), stop_timeout=0.5
    )
    control = started(sleeper(tmp_path, "A"), sleeper(tmp_path, "B"), forker)
    watch = CountWatch(control)
    forks = 0
    try:
        for _ in range(12):
            statuses = {s.component: s for s in watch.statuses()}
            step = rng.choice(["kill", "stop", "start", "fork", "nothing"])
            name = rng.choice(["A", "B", "F"])
            if step == "kill" and statuses[name].pids:
                victim = rng.choice(statuses[name].pids)
                os.kill(victim, signal.SIGKILL)
                wait_for(lambda: ended(victim), 30, f"process {victim} ended by SIGKILL", step=0.01)
            elif step == "stop":
                control.stop(name)
            elif step == "start":
                control.start(name)
                control.wait_ready(name, 10.0)
            elif step == "fork" and statuses["F"].pids and str(statuses["F"].state) == "running":
                forks += 1
                Path(f"{trigger}.{forks}").write_text("")
                wait_for(Path(f"{trigger}.{forks}.done").exists, 30, f"fork {forks} served", step=0.01)
            watch.wait(0.0)
            assert counts(watch.statuses()) == counts(control.statuses()), step
    finally:
        watch.close()
        control.close()
