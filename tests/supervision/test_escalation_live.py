"""Escalation an operator can see and end, budgets of one stack's life: a real launcher over Zenoh,
real `mbd supervise` processes killed and restarted, a component that dies at every start."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import pytest

from mbd.models.reader import load_model
from mbd.observers.session import free_endpoint
from mbd.repair.launch import parse_launch_specs
from mbd.repair.local_process import LocalProcessControl, popen_dying_with_parent, stop_process_group
from mbd.repair.stack import StackIdentity, new_identity
from mbd.repair.zenoh_server import ProcessControlServer
from mbd.robot.transport import open_client, open_router

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MODEL = """<model name="flaky-pair" format="1">
  <component name="steady" processes="1"/>
  <component name="flaky" processes="1"/>
  <observer kind="processes" component="steady" period-ms="200" grace-ms="0"/>
  <observer kind="processes" component="flaky" period-ms="200" grace-ms="0"/>
  <repair>
    <budget restarts="2" within-s="600"/>
    <budget component="flaky" restarts="20" within-s="600"/>
    <stop timeout-s="2"/>
  </repair>
  <launch component="steady" command="python steady.py" cwd="." ready="alive:0.3" ready-timeout-s="15"/>
  <launch component="flaky" command="python flaky.py" cwd="." ready="alive:0.3" ready-timeout-s="15"/>
</model>
"""
STEADY = "import time\nwhile True:\n    time.sleep(1)\n"
FLAKY = "import sys, time\ntime.sleep(1.5)\nsys.exit(3)  # dies at every start, once it counted as up\n"


class Launcher:
    """A stack's launcher in this process: the model's processes, served over a Zenoh router."""

    def __init__(self, folder: Path, model: Path) -> None:
        self.identity: StackIdentity = new_identity()
        self.endpoint = free_endpoint()
        specs = [
            dataclasses.replace(s, env={**s.env, **self.identity.environment()})
            for s in parse_launch_specs(load_model(model))
        ]
        self.router = open_router(self.endpoint)
        self.control = LocalProcessControl(specs, log_dir=folder)
        for name in ("steady", "flaky"):
            self.control.start(name)
        self.server = ProcessControlServer(self.router, self.control, identity=self.identity)

    def close(self) -> None:
        self.server.close()
        self.control.close(timeout=1.0)
        self.router.close()


class Supervisor:
    """``mbd supervise`` on a launcher, its events read back from its log."""

    def __init__(self, folder: Path, model: Path, launcher: Launcher, history: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.events_path = folder / "events.jsonl"
        self.stderr_path = folder / "stderr.txt"
        self.process = popen_dying_with_parent(
            [
                sys.executable,
                "-m",
                "mbd",
                "supervise",
                str(model),
                "--connect",
                launcher.endpoint,
                "--history",
                str(history),
                "--events",
                str(self.events_path),
                "--format",
                "json",
                "--stable",
                "0.5",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=open(self.stderr_path, "wb"),
            start_new_session=True,
        )

    def events(self) -> list[dict[str, Any]]:
        if not self.events_path.exists():
            return []
        return [json.loads(line) for line in self.events_path.read_text().splitlines() if line.strip()]

    def kinds(self, kind: str) -> list[dict[str, Any]]:
        return [e for e in self.events() if e["kind"] == kind]

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def wait(self, what: Callable[[], bool], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not what():
            assert self.process.poll() is None, self.stderr()[-2000:]
            assert time.monotonic() < deadline, [(e["kind"], e.get("outcome", "")) for e in self.events()][-30:]
            time.sleep(0.2)

    def stop(self, sig: int = signal.SIGTERM) -> None:
        if self.process.poll() is None:
            if sig == signal.SIGKILL:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(10)
            else:
                stop_process_group(self.process, 15)


@pytest.fixture
def model(tmp_path: Path) -> Path:
    (tmp_path / "steady.py").write_text(STEADY)
    (tmp_path / "flaky.py").write_text(FLAKY)
    path = tmp_path / "model.xml"
    path.write_text(MODEL)
    return path


@pytest.fixture
def started() -> Iterator[list[Any]]:
    things: list[Any] = []
    yield things
    for thing in reversed(things):
        try:
            thing.stop() if isinstance(thing, Supervisor) else thing.close()
        except Exception:
            pass


def _health(endpoint: str) -> dict[str, Any]:
    session = open_client(endpoint, role="operator")
    try:
        for _ in range(20):
            for reply in session.get("robot/supervisor/health", timeout=5.0):
                if reply.ok is not None:
                    return dict(json.loads(reply.ok.payload.to_bytes()))
            time.sleep(0.5)
    finally:
        session.close()
    raise AssertionError("no health answer")


def _history(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", "history", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.timeout(900)
def test_a_spent_stack_budget_is_refused_visibly_survives_a_supervisor_restart_and_ends_with_an_acknowledgement(
    tmp_path: Path, model: Path, started: list[Any]
) -> None:
    history = tmp_path / "history.json"
    launcher = Launcher(tmp_path / "logs1", model)
    started.append(launcher)
    first = Supervisor(tmp_path / "first", model, launcher, history)
    started.append(first)
    # flaky dies at every start: two repairs, then the stack's budget is spent
    first.wait(lambda: bool(first.kinds("escalation")), 300)
    assert [r["outcome"] for r in first.kinds("repair")][:3] == ["repaired", "repaired", "escalated"]
    first.wait(lambda: bool(first.kinds("repair-refused")), 120)
    refused = first.kinds("repair-refused")[0]
    assert refused["budget"] == "the stack" and "flaky" in refused["chosen"]
    assert "restart budget of the stack spent: 2 restarts within 600 s" in refused["reason"]
    assert f"mbd history reset --history {history}" in refused["acknowledge"] and "since" in refused["reason"]
    assert "history/reset" in refused["acknowledge"]
    assert refused["since"] <= refused["at"]
    health = _health(launcher.endpoint)
    assert "restart budget of the stack spent" in health["escalated"]
    shown = json.loads(_history("show", "--history", str(history), "--format", "json").stdout)
    assert shown["stack"] == launcher.identity.stack_id
    assert [a["outcome"] for a in shown["attempts"]][:3] == ["repaired", "repaired", "escalated"]
    assert len(shown["escalations"]) == 1 and shown["acknowledgements"] == [] and shown["escalated"]

    # a supervisor killed and restarted on the escalated stack stays escalated, and says so at start
    first.stop(signal.SIGKILL)
    second = Supervisor(tmp_path / "second", model, launcher, history)
    started.append(second)
    second.wait(lambda: bool(second.kinds("started")), 120)
    assert second.kinds("started")[0]["stack"] == launcher.identity.stack_id
    assert "restart budget of the stack spent" in second.kinds("started")[0]["escalated"]
    said = [line for line in second.stderr().splitlines() if "escalated" in line]
    assert len(said) == 1 and "mbd history reset" in said[0], second.stderr()
    steady_pid = launcher.control.status("steady").pids[0]
    os.kill(steady_pid, signal.SIGKILL)  # a new fault: refused, with the reason
    second.wait(lambda: any("steady" in e["chosen"] for e in second.kinds("repair-refused")), 120)
    assert not second.kinds("repair-started")
    assert "restart budget of the stack spent" in _health(launcher.endpoint)["escalated"]

    # the operator acknowledges: recorded (nothing deleted), and the standing fault is repaired
    size = history.stat().st_size
    done = _history("reset", "--history", str(history))
    assert done.returncode == 0 and "acknowledged" in done.stdout, done.stderr
    assert history.stat().st_size > size
    second.wait(lambda: bool(second.kinds("acknowledged")), 60)
    second.wait(
        lambda: any(
            r["outcome"] == "repaired" and r["at"] > second.kinds("acknowledged")[0]["at"]
            for r in second.kinds("repair")
        ),
        180,
    )
    assert launcher.control.status("steady").pids and launcher.control.status("steady").pids[0] != steady_pid
    shown = json.loads(_history("show", "--history", str(history), "--format", "json").stdout)
    assert len(shown["acknowledgements"]) == 1 and shown["acknowledgements"][0]["by"] == "mbd history reset"
    second.stop()
    launcher.close()
    started.remove(launcher)

    # a new stack, after the old one stopped, with the same history: its faults are repaired, no reset
    fresh = Launcher(tmp_path / "logs2", model)
    started.append(fresh)
    third = Supervisor(tmp_path / "third", model, fresh, history)
    started.append(third)
    third.wait(lambda: bool(third.kinds("started")), 120)
    assert third.kinds("started")[0]["escalated"] == "" and "escalated" not in third.stderr()
    third.wait(lambda: any(r["outcome"] == "repaired" for r in third.kinds("repair")), 300)
    assert not third.kinds("repair-refused")
    shown = json.loads(_history("show", "--history", str(history), "--format", "json").stdout)
    assert shown["stack"] == fresh.identity.stack_id and shown["acknowledgements"] == []
    assert all(a["stack"] == fresh.identity.stack_id for a in shown["attempts"])

    # flaky spends the new stack's budget too; the acknowledgement as a query: the control
    # identities may ask it, a reading identity may not
    third.wait(lambda: bool(third.kinds("escalation")), 300)
    assert _query(fresh.endpoint, "observer", "robot/supervisor/history/reset") is None
    assert not third.kinds("acknowledged")
    shown_by_query = _query(fresh.endpoint, "observer", "robot/supervisor/history/show")
    assert shown_by_query is not None and shown_by_query["stack"] == fresh.identity.stack_id
    answer = _query(fresh.endpoint, "operator", "robot/supervisor/history/reset")
    assert answer is not None and answer["acknowledged"] is True and "restart budget" in answer["ended"]
    third.wait(lambda: bool(third.kinds("acknowledged")), 30)
    assert "robot/supervisor/history/reset" in third.kinds("acknowledged")[0]["by"]


def _query(endpoint: str, role: str, key: str) -> dict[str, Any] | None:
    session = open_client(endpoint, role=role)
    try:
        for reply in session.get(key, timeout=5.0):
            if reply.ok is not None:
                return dict(json.loads(reply.ok.payload.to_bytes()))
    finally:
        session.close()
    return None


def test_history_show_and_reset_of_an_older_file_without_stacks(tmp_path: Path) -> None:
    history = tmp_path / "old.json"
    history.write_text(
        json.dumps(
            {
                "format": 1,
                "entries": [
                    {
                        "kind": "attempt",
                        "restart_set": ["CAN"],
                        "at": 1.0,
                        "wall": 1.0,
                        "outcome": "escalated",
                        "detail": "restart budget of the stack spent: 10 restarts within 600 s",
                        "failed": ["CAN"],
                    }
                ],
            }
        )
    )
    shown = _history("show", "--history", str(history))
    assert shown.returncode == 0 and "escalated: restart budget of the stack spent" in shown.stdout, shown.stderr
    done = _history("reset", "--history", str(history), "--by", "night shift")
    assert done.returncode == 0 and "restart budget of the stack spent" in done.stdout
    data = json.loads(_history("show", "--history", str(history), "--format", "json").stdout)
    assert data["escalated"] == "" and len(data["attempts"]) == 1 and data["acknowledgements"][0]["by"] == "night shift"


def test_history_needs_a_model_or_a_file_and_says_so_in_one_line(tmp_path: Path) -> None:
    done = _history("show")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and "--history" in done.stderr
    (tmp_path / "bad.json").write_text("{not json\n")
    bad = _history("show", "--history", str(tmp_path / "bad.json"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "bad.json" in bad.stderr
