"""The web stack example on real programs nobody here wrote: nginx as a reverse proxy, a small
backend, redis-server as its store; supervised with ``mbd supervise --launch`` and only
``http``/``tcp`` observers.  Three faults, each told apart by the observers and repaired by
restarting what the diagnosis and the dependencies say."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import psutil
import pytest

from mbd.supervision import EventKind, Repair, RepairStarted

from .web_stack_helpers import ZENOH_THREADS, SupervisedStack, programs, require_programs, thread_names, wait_for

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def _nginx_port(folder: Path) -> int:
    text = (folder / "nginx.conf").read_text()
    return int(text.split("listen 127.0.0.1:")[1].split(";")[0])


def _fault(
    stack: SupervisedStack, fault: str, before: dict[str, int]
) -> tuple[list[list[str]], RepairStarted, dict[str, int]]:
    repairs = stack.count(EventKind.REPAIR)
    recovered = stack.count(EventKind.RECOVERED)
    if fault == "stop backend":
        os.kill(before["backend"], signal.SIGSTOP)
    elif fault == "kill redis":
        os.kill(before["redis"], signal.SIGKILL)
    else:  # nginx dies: its master and its worker
        os.killpg(os.getpgid(before["nginx"]), signal.SIGKILL)
    wait_for(lambda: stack.count(EventKind.REPAIR) > repairs, 90, f"the repair after {fault}")
    wait_for(lambda: stack.count(EventKind.RECOVERED) > recovered, 60, f"recovery after {fault}")
    events = stack.read()
    repair = [e for e in events if isinstance(e, Repair)][-1]
    assert repair.outcome == "repaired"
    started = [e for e in events if isinstance(e, RepairStarted)][-1]
    diagnosis = [e for e in events if e.KIND is EventKind.DIAGNOSIS][-1]
    after = wait_for(lambda: (lambda p: p if len(p) == 3 else None)(programs(stack.process.pid)), 30, "the programs")
    return [sorted(d) for d in diagnosis.diagnoses], started, after


@pytest.mark.timeout(400)
def test_stopped_backend_dead_redis_and_dead_nginx_are_each_diagnosed_and_restarted_alone(tmp_path: Path) -> None:
    require_programs()
    stack = SupervisedStack(tmp_path)
    try:
        before = stack.running()
        url = f"http://127.0.0.1:{_nginx_port(tmp_path)}/api/visits"
        wait_for(lambda: urllib.request.urlopen(url, timeout=5).status == 200, 30, "the site")
        # nothing of Zenoh in a supervisor whose observers speak HTTP and TCP only
        assert not [n for n in thread_names(stack.process.pid) if n.startswith(ZENOH_THREADS)]

        diagnoses, started, after = _fault(stack, "stop backend", before)
        assert diagnoses == [["backend"]]  # the proxy answers 502/504, but nginx itself is fine
        assert (tuple(started.stop_order), tuple(started.start_order)) == (("backend",), ("backend",))
        assert after["nginx"] == before["nginx"] and after["redis"] == before["redis"]
        assert after["backend"] != before["backend"]
        assert (
            not psutil.pid_exists(before["backend"])
            or psutil.Process(before["backend"]).status() == psutil.STATUS_ZOMBIE
        )

        before = after
        diagnoses, started, after = _fault(stack, "kill redis", before)
        assert diagnoses == [["redis"]]
        # the backend depends strongly on redis (it writes its data when it starts): restarted with it
        assert (tuple(started.stop_order), tuple(started.start_order)) == (("backend", "redis"), ("redis", "backend"))
        assert after["nginx"] == before["nginx"]
        assert after["redis"] != before["redis"] and after["backend"] != before["backend"]

        before = after
        diagnoses, started, after = _fault(stack, "kill nginx", before)
        assert diagnoses == [["nginx"]]
        assert (tuple(started.stop_order), tuple(started.start_order)) == (("nginx",), ("nginx",))
        assert after["backend"] == before["backend"] and after["redis"] == before["redis"]
        assert urllib.request.urlopen(url, timeout=5).status == 200
    finally:
        out, err = stack.stop()
    assert stack.process.returncode == 0, err
    assert "diagnosis: {backend}" in out and "diagnosis: {redis}" in out and "diagnosis: {nginx}" in out
    assert programs(stack.process.pid) == {}


def test_supervise_launch_with_only_probe_observers_opens_no_zenoh_session(tmp_path: Path) -> None:
    model = tmp_path / "probe.xml"
    model.write_text(
        '<model name="probe" format="1">\n'
        '  <component name="job" processes="1"><output connection="work"/></component>\n'
        '  <connection name="work"/>\n'
        '  <observer kind="command" connection="work" command="true" period-ms="100"/>\n'
        '  <observer kind="tcp" connection="work" address="127.0.0.1:1" period-ms="100" grace-ms="60000"/>\n'
        '  <launch component="job" command="python -c \'import signal; signal.pause()\'" ready="alive:0.1"/>\n'
        "</model>\n"
    )
    code = (
        "import sys, zenoh\n"
        "def refuse(*args, **kwargs):\n"
        "    raise SystemExit('a Zenoh session was opened')\n"
        "zenoh.open = refuse\n"
        "from mbd.cli.main import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "supervise",
            str(model),
            "--launch",
            "--duration",
            "3",
            "--history",
            str(tmp_path / "h.json"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    assert "a Zenoh session was opened" not in done.stderr
    assert "supervisor started: model " in done.stdout


@pytest.mark.timeout(300)
def test_the_readme_commands_run_the_web_stack(tmp_path: Path) -> None:
    require_programs()
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = text.split("## Supervise a stack of ordinary programs", 1)[1].split("\n## ", 1)[0]
    block = section.split("```sh\n", 1)[1].split("```", 1)[0]
    commands = [line.replace("/tmp/web-stack", str(tmp_path / "web-stack")) for line in block.splitlines() if line]
    assert [c.split()[:2] for c in commands] == [["python", "sam_models/web_stack/prepare.py"], ["mbd", "supervise"]]
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    prepared = subprocess.run(
        [sys.executable, *commands[0].split()[1:]], cwd=root, capture_output=True, text=True, timeout=60, env=env
    )
    assert prepared.returncode == 0, prepared.stderr
    assert prepared.stdout.strip() == str(tmp_path / "web-stack" / "web_stack.xml")
    site = prepared.stderr.split("site: ", 1)[1].split()[0]
    supervisor = subprocess.Popen(
        [sys.executable, "-m", "mbd", *commands[1].split()[1:], "--duration", "60"],
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        wait_for(lambda: (lambda p: p if len(p) == 3 else None)(programs(supervisor.pid)), 90, "the programs")

        def visits() -> bool:
            try:
                with urllib.request.urlopen(site, timeout=2) as answer:
                    return b'"visits"' in answer.read()
            except OSError:
                return False

        wait_for(visits, 60, "the site")
    finally:
        supervisor.send_signal(signal.SIGTERM)
        out, err = supervisor.communicate(timeout=60)
    assert supervisor.returncode == 0, err
    assert "supervisor started: model " in out and "diagnosis" not in out
