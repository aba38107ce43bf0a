"""LocalProcessControl with real child processes: groups, readiness, graceful and forced stop."""

from __future__ import annotations

import os
import signal
import sys
import time

import psutil
import pytest

from mbd.errors import UsageError
from mbd.repair import LaunchSpec, LocalProcessControl, ProcessControl, Readiness

from . import children
from .helpers import gone, script

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def _dead(pid: int) -> bool:
    return gone(pid)


@pytest.fixture
def control_factory():
    made = []

    def make(*specs):
        control = LocalProcessControl(list(specs))
        made.append(control)
        return control

    yield make
    for control in made:
        control.close()


def spec(tmp_path, name, body, *args, **kw):
    return LaunchSpec(name, script(tmp_path, name, body) + tuple(args), **kw)


def test_local_process_control_implements_the_process_control_interface(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER))
    assert isinstance(control, ProcessControl)
    assert control.components() == ("A",)
    assert control.status("A").state == "stopped"


def test_started_component_leads_its_own_process_group_and_becomes_ready(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, ready=Readiness.alive(0.2)))
    status = control.start("A")
    assert status.state == "starting" and len(status.pids) == 1
    pid = status.pids[0]
    assert os.getpgid(pid) == pid != os.getpgid(0)
    t0 = time.monotonic()
    assert control.wait_ready("A", 5.0)
    assert time.monotonic() - t0 >= 0.1
    assert control.status("A").state == "running"
    assert control.start("A").pids == (pid,)  # starting a running component is a no-op


def test_well_behaved_process_stops_on_sigterm_and_is_reaped(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, stop_timeout=0.5))
    pid = control.start("A").pids[0]
    assert control.wait_ready("A", 5.0)
    status = control.stop("A")
    assert status.state == "stopped" and status.detail == "terminated"
    assert status.exit_code == -signal.SIGTERM
    assert not psutil.pid_exists(pid)  # reaped: no zombie of ours
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def test_process_ignoring_sigterm_is_killed_after_its_stop_timeout(tmp_path, control_factory):
    control = control_factory(
        spec(
            tmp_path,
            "A",
            children.IGNORES_SIGTERM,
            str(tmp_path / "flag"),
            stop_timeout=0.3,
            ready=Readiness.by_probe((tmp_path / "flag").exists),
        )
    )
    pid = control.start("A").pids[0]
    assert control.wait_ready("A", 5.0)
    t0 = time.monotonic()
    status = control.stop("A")
    elapsed = time.monotonic() - t0
    assert status.detail == "killed after 0.3 s"
    assert status.exit_code == -signal.SIGKILL
    assert elapsed >= 0.3
    assert not psutil.pid_exists(pid)


def test_stop_timeout_argument_overrides_the_launch_description(tmp_path, control_factory):
    control = control_factory(
        spec(
            tmp_path,
            "A",
            children.IGNORES_SIGTERM,
            str(tmp_path / "flag"),
            stop_timeout=30,
            ready=Readiness.by_probe((tmp_path / "flag").exists),
        )
    )
    control.start("A")
    assert control.wait_ready("A", 5.0)
    t0 = time.monotonic()
    assert control.stop("A", timeout=0.2).detail == "killed after 0.2 s"
    assert time.monotonic() - t0 < 5


def test_sigstopped_process_is_continued_stopped_and_restarted(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, stop_timeout=0.5))
    pid = control.start("A").pids[0]
    assert control.wait_ready("A", 5.0)
    os.killpg(pid, signal.SIGSTOP)
    deadline = time.monotonic() + 5
    while psutil.Process(pid).status() != psutil.STATUS_STOPPED and time.monotonic() < deadline:
        time.sleep(0.01)
    assert "SIGSTOP" in control.status("A").detail
    status = control.stop("A")
    assert status.detail == "terminated"  # SIGCONT let it act on the SIGTERM; no SIGKILL was needed
    assert not psutil.pid_exists(pid)
    again = control.start("A")
    assert again.pids and again.pids[0] != pid
    assert control.wait_ready("A", 5.0)
    assert control.status("A").state == "running"


def test_process_with_children_of_its_own_leaves_none_behind(tmp_path, control_factory):
    pidfile = tmp_path / "kids"
    control = control_factory(
        spec(
            tmp_path,
            "A",
            children.WITH_CHILDREN,
            str(pidfile),
            processes=3,
            stop_timeout=0.3,
            ready=Readiness.by_probe(pidfile.exists),
        )
    )
    main = control.start("A").pids[0]
    assert control.wait_ready("A", 10.0)
    kids = [int(p) for p in pidfile.read_text().split()]
    status = control.status("A")
    assert set(status.pids) == {main, *kids} and status.expected == 3
    assert os.getpgid(kids[1]) != main  # one child left the group
    stopped = control.stop("A")
    assert stopped.pids == ()
    for pid in [main, *kids]:
        assert _dead(pid), f"process {pid} was left behind"


def test_descendant_that_left_the_group_is_stopped_even_after_its_parent_died(tmp_path, control_factory):
    pidfile = tmp_path / "kids"
    control = control_factory(
        spec(
            tmp_path,
            "A",
            children.WITH_CHILDREN,
            str(pidfile),
            processes=3,
            stop_timeout=0.3,
            ready=Readiness.by_probe(pidfile.exists),
        )
    )
    main = control.start("A").pids[0]
    assert control.wait_ready("A", 10.0)
    kids = [int(p) for p in pidfile.read_text().split()]
    control.status("A")  # the controller looks (a supervisor does so all the time)
    os.kill(main, signal.SIGKILL)  # the parent dies; its setsid child is orphaned
    deadline = time.monotonic() + 5
    while control.status("A").state != "exited" and time.monotonic() < deadline:
        time.sleep(0.02)
    status = control.status("A")
    assert status.state == "exited" and set(status.pids) == set(kids)
    control.stop("A")
    for pid in kids:
        assert _dead(pid)


def test_process_that_exits_at_once_is_never_ready(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.EXITS_AT_ONCE, ready=Readiness.alive(30.0)))
    control.start("A")
    t0 = time.monotonic()
    assert not control.wait_ready("A", 60.0)
    assert time.monotonic() - t0 < 30  # it returned when the process exited, not at the timeout
    status = control.status("A")
    assert status.state == "exited" and status.exit_code == 3 and status.pids == ()


def test_readiness_by_command_waits_for_the_probe_to_succeed(tmp_path, control_factory):
    flag = tmp_path / "up"
    control = control_factory(
        spec(
            tmp_path,
            "A",
            children.READY_LATER,
            str(flag),
            "0.3",
            ready=Readiness.by_command(
                [sys.executable, "-c", f"import os,sys; sys.exit(0 if os.path.exists({str(flag)!r}) else 1)"]
            ),
        )
    )
    control.start("A")
    assert control.wait_ready("A", 10.0)
    assert flag.exists()


def test_readiness_times_out_when_the_probe_never_holds(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, ready=Readiness.by_probe(lambda: False)))
    control.start("A")
    t0 = time.monotonic()
    assert not control.wait_ready("A", 0.3)
    assert 0.3 <= time.monotonic() - t0 < 3
    assert control.status("A").state == "starting"


def test_a_command_that_cannot_run_is_reported_failed(tmp_path, control_factory):
    control = control_factory(LaunchSpec("A", (str(tmp_path / "no-such-program"),)))
    status = control.start("A")
    assert status.state == "failed" and "cannot start" in status.detail
    assert not control.wait_ready("A", 0.2)


def test_environment_and_working_folder_come_from_the_launch_description(tmp_path, control_factory):
    out = tmp_path / "env.txt"
    body = (
        "import os, pathlib, time\npathlib.Path('env.txt').write_text(os.environ['MBD_TEST_VALUE'])\ntime.sleep(600)\n"
    )
    control = control_factory(
        spec(
            tmp_path,
            "A",
            body,
            env={"MBD_TEST_VALUE": "hello"},
            cwd=str(tmp_path),
            ready=Readiness.by_probe(out.exists),
        )
    )
    control.start("A")
    assert control.wait_ready("A", 10.0)
    assert out.read_text() == "hello"


def test_close_stops_everything_started(tmp_path):
    with LocalProcessControl([spec(tmp_path, "A", children.SLEEPER), spec(tmp_path, "B", children.SLEEPER)]) as control:
        pids = [control.start("A").pids[0], control.start("B").pids[0]]
    for pid in pids:
        assert not psutil.pid_exists(pid)


LAUNCHER = """
import sys, time
from mbd.repair import LaunchSpec, LocalProcessControl, Readiness
die = sys.argv[2] == "die"
spec = LaunchSpec("A", (sys.executable, "-c", "import time; time.sleep(600)"), ready=Readiness.alive(0.05))
control = LocalProcessControl([spec], die_with_parent=die, state_dir=sys.argv[1])
import threading
box = []
worker = threading.Thread(target=lambda: box.append(control.start("A")))  # forked from a short-lived thread
worker.start(); worker.join()
time.sleep(0.3)  # the short-lived thread has ended: the child must live on
print(" ".join(str(p) for p in control.status("A").pids), flush=True)
time.sleep(600)
"""


def _launch_and_kill(tmp_path, mode):
    import signal
    import subprocess
    import sys

    launcher = subprocess.Popen(
        [sys.executable, "-c", LAUNCHER, str(tmp_path / "state"), mode], stdout=subprocess.PIPE, text=True
    )
    try:
        assert launcher.stdout is not None
        pids = [int(p) for p in launcher.stdout.readline().split()]
        assert pids and all(psutil.pid_exists(p) for p in pids)
    finally:
        launcher.send_signal(signal.SIGKILL)
        launcher.wait()
    return pids


def test_a_launchers_children_die_with_it_when_it_is_sigkilled(tmp_path):
    pids = _launch_and_kill(tmp_path, "die")
    assert all(gone(p, within=5.0) for p in pids)


def test_the_next_launcher_ends_the_processes_a_dead_one_left_from_its_pid_files(tmp_path):
    pids = _launch_and_kill(tmp_path, "stay")  # no PR_SET_PDEATHSIG: they outlive it
    time.sleep(0.3)
    assert all(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)
    spec = LaunchSpec("A", (sys.executable, "-c", "import time; time.sleep(600)"), ready=Readiness.alive(0.05))
    control = LocalProcessControl([spec], state_dir=tmp_path / "state")
    try:
        assert sorted(control.ended_leftovers) == sorted(pids)
        assert all(gone(p, within=5.0) for p in pids)
        assert not list((tmp_path / "state").glob("*.pid"))
    finally:
        control.close()


def test_stopping_a_process_group_ends_a_leader_that_ignores_sigterm_and_its_children() -> None:
    import subprocess

    from mbd.repair.local_process import stop_process_group

    body = (
        "import signal, subprocess, sys, time\n"
        "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n"
        "print(child.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    leader = subprocess.Popen([sys.executable, "-c", body], stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert leader.stdout is not None
    child = int(leader.stdout.readline())
    started = time.monotonic()
    stop_process_group(leader, 0.5)
    assert leader.returncode == -signal.SIGKILL
    assert time.monotonic() - started >= 0.5
    deadline = time.monotonic() + 5
    while not _dead(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _dead(child)
    stop_process_group(leader, 0.5)  # a group already gone is no error


def test_states_follow_the_processes_a_start_without_wait_ready_becomes_running(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, ready=Readiness.alive(0.2)))
    assert control.start("A").state == "starting"
    deadline = time.monotonic() + 10
    while control.status("A").state == "starting" and time.monotonic() < deadline:
        time.sleep(0.05)  # nobody calls wait_ready: the status itself sees the rule hold
    assert control.status("A").state == "running"


def test_a_running_component_marked_failed_runs_and_one_whose_processes_are_gone_is_failed(tmp_path, control_factory):
    control = control_factory(spec(tmp_path, "A", children.SLEEPER, ready=Readiness.alive(0.1)))
    control.start("A")
    assert control.wait_ready("A", 5.0)
    control.mark_failed("A", "budget spent")
    marked = control.status("A")
    assert marked.state == "running" and "marked failed (budget spent)" in marked.detail
    control.stop("A")
    assert control.status("A").state == "failed"
    control.start("A")  # started again: the mark is gone
    assert control.wait_ready("A", 5.0) and control.status("A").state == "running"


def test_components_stopped_together_all_get_sigterm_before_the_first_has_exited(tmp_path, control_factory):
    log = tmp_path / "stops.log"
    control = control_factory(
        *(
            spec(tmp_path, name, children.LINGERS_AFTER_SIGTERM, str(log), name, "3", stop_timeout=30.0)
            for name in ("A", "B", "C")
        )
    )
    for name in "ABC":
        control.start(name)
        assert control.wait_ready(name, 5.0)
    statuses = control.stop_many(["A", "B", "C"])
    assert [s.component for s in statuses] == ["A", "B", "C"]
    assert all(s.state == "stopped" and not s.pids and s.detail == "terminated" for s in statuses)
    lines = [line.split() for line in log.read_text().splitlines()]
    terms = {name: float(at) for kind, name, at in lines if kind == "term"}
    exits = {name: float(at) for kind, name, at in lines if kind == "exit"}
    assert set(terms) == set(exits) == {"A", "B", "C"}
    assert max(terms.values()) < min(exits.values())  # each lingered 3 s: signalled together, not in turn


def test_stop_many_kills_each_component_after_its_own_timeout_and_skips_what_never_started(tmp_path, control_factory):
    ready = tmp_path / "ignoring"
    control = control_factory(
        spec(tmp_path, "A", children.IGNORES_SIGTERM, str(ready), stop_timeout=0.3),
        spec(tmp_path, "B", children.SLEEPER),
        spec(tmp_path, "C", children.SLEEPER),
    )
    control.start("A")
    control.start("B")
    deadline = time.monotonic() + 10
    while not ready.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    a, b, c = control.stop_many(["A", "B", "C"], [None, 5.0, None])
    assert a.state == "stopped" and a.detail.startswith("killed after 0.3 s")
    assert b.state == "stopped" and b.detail == "terminated"
    assert c.state == "stopped" and c.detail == "not started"
    with pytest.raises(UsageError):
        control.stop_many(["A", "B"], [1.0])  # one timeout per component


def test_the_incremental_process_table_agrees_with_a_full_read_of_proc(tmp_path, control_factory):
    from mbd.repair import local_process

    control = control_factory(spec(tmp_path, "A", children.WITH_CHILDREN, str(tmp_path / "pids")))
    control.start("A")
    time.sleep(2.5)  # older than the cache's young period: the second pass reuses what it read
    local_process._process_table()
    children_cached, groups_cached = local_process._process_table()
    full = local_process._StatCache()
    children_full, groups_full = full.table()
    mine = {p.pid for p in psutil.Process().children(recursive=True)} | {os.getpid()}
    for pid in mine:
        if pid in groups_full and pid in groups_cached:  # listed by both passes
            assert groups_cached[pid] == groups_full[pid]
            assert sorted(c for c in children_cached.get(pid, []) if c in groups_full) == sorted(
                c for c in children_full.get(pid, []) if c in groups_cached
            )
    assert control.status("A").state in ("running", "starting") and len(control.status("A").pids) >= 2
