"""Observers against the real thing: Zenoh sessions on loopback, child processes,
a python-can bus.  Every child is killed at the end of its test."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Callable, Iterator

import can
import pytest

from mbd.observers.monitor import Monitor
from mbd.observers.periodic import EveryPeriod
from mbd.observers.session import free_endpoint, open_session

from .observer_helpers import declaration, robot_model

CHILDREN = str(Path(__file__).with_name("observer_children.py"))


@pytest.fixture
def listening() -> Iterator[tuple[str, object]]:
    """A Zenoh session listening on a free loopback endpoint."""
    endpoint = free_endpoint()
    session = open_session(listen=[endpoint])
    try:
        yield endpoint, session
    finally:
        session.close()


class Child:
    """A child process that says ``ready`` on stdout."""

    def __init__(self, *args: str) -> None:
        self.process = subprocess.Popen(
            [sys.executable, *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self.expect("ready")

    def expect(self, word: str, timeout: float = 15.0) -> None:
        stdout = self.process.stdout
        assert stdout is not None
        result: list[str] = []
        reader = threading.Thread(target=lambda: result.append(stdout.readline()))
        reader.start()
        reader.join(timeout)
        assert result and result[0].strip() == word, f"child did not say {word!r}"

    def send(self, line: str) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(line + "\n")
        self.process.stdin.flush()

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=10)
        for stream in (self.process.stdin, self.process.stdout):
            if stream is not None:
                stream.close()


@pytest.fixture
def children() -> Iterator[Callable[..., Child]]:
    started: list[Child] = []

    def start(*args: str) -> Child:
        child = Child(*args)
        started.append(child)
        return child

    try:
        yield start
    finally:
        for child in started:
            child.kill()


def run_until(
    monitor: Monitor, atom: str, value: bool | None, timeout: float, tick: float = 0.002
) -> list[tuple[float, bool | None]]:
    """Step the monitor on the real clock until ``atom`` has ``value``; every step's
    (time, value) is returned."""
    steps: list[tuple[float, bool | None]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        now = time.monotonic()
        monitor.step(now)
        steps.append((now, monitor.values[atom]))
        if monitor.values[atom] is value:
            return steps
        time.sleep(tick)
    raise AssertionError(f"{atom} did not become {value} within {timeout} s: {monitor.values}")


@pytest.mark.live
def test_periodic_observer_reports_a_stopped_50_hz_publisher_within_two_periods(
    listening: tuple[str, object], children: Callable[..., Child]
) -> None:
    endpoint, session = listening
    key = f"test/{uuid.uuid4().hex}/tick"
    model = robot_model(declaration("periodic", connection="MotionDelta", key=key, period_ms="20", grace_ms="0"))
    with Monitor(model) as monitor:
        monitor.setup(session)
        publisher = children(CHILDREN, "publish", endpoint, key, "50")
        run_until(monitor, "correct(MotionDelta)", True, timeout=15)
        run_until(monitor, "correct(MotionDelta)", True, timeout=1, tick=0.001)  # keep it warm
        publisher.kill()
        steps = run_until(monitor, "correct(MotionDelta)", False, timeout=5)
        observer = monitor.observers[0]
        assert isinstance(observer, EveryPeriod)
        last = observer.last_at
        assert last is not None
        period = 0.020
        due = next(i for i, (at, _) in enumerate(steps) if at > last + period)
        at, value = steps[due]
        assert value is False  # false at the first evaluation after the period ran out
        assert all(v is True for t, v in steps[:due])
        late_tick = due > 0 and at - steps[due - 1][0] > period
        assert at - last <= 2 * period or late_tick, f"false {at - last:.3f} s after the last sample"


@pytest.mark.live
def test_processes_observer_reports_a_killed_process(children: Callable[..., Child]) -> None:
    marker = f"mbd-test-process-{uuid.uuid4().hex}"
    model = robot_model(
        declaration("processes", component="MO", pattern=marker, count="1", period_ms="50", grace_ms="0")
    )
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)", marker], stdin=subprocess.DEVNULL)
    try:
        with Monitor(model) as monitor:
            monitor.setup(None)
            run_until(monitor, "correct_processes(MO)", True, timeout=10, tick=0.02)
            sleeper.kill()  # not reaped yet: a zombie does not count
            run_until(monitor, "correct_processes(MO)", False, timeout=10, tick=0.02)
            sleeper.wait(timeout=10)
    finally:
        if sleeper.poll() is None:
            sleeper.kill()
        sleeper.wait(timeout=10)


@pytest.mark.live
def test_processes_observer_counts_processes_matched_by_name(children: Callable[..., Child]) -> None:
    marker = uuid.uuid4().hex[:12]
    model = robot_model(
        declaration("processes", component="BE", pattern=f"^{marker}$", match="name", period_ms="50", grace_ms="0")
    )
    script = f"import ctypes, time; ctypes.CDLL(None).prctl(15, b'{marker}', 0, 0, 0); print('ready', flush=True); time.sleep(120)"
    first = children("-c", script)
    with Monitor(model) as monitor:
        monitor.setup(None)
        run_until(monitor, "correct_processes(BE)", False, timeout=10, tick=0.02)  # 1 of 2
        children("-c", script)
        run_until(monitor, "correct_processes(BE)", True, timeout=10, tick=0.02)
        first.kill()
        run_until(monitor, "correct_processes(BE)", False, timeout=10, tick=0.02)


@pytest.mark.live
def test_liveliness_observer_follows_a_token_undeclared_and_a_session_killed(
    listening: tuple[str, object], children: Callable[..., Child]
) -> None:
    endpoint, session = listening
    token = f"test/{uuid.uuid4().hex}/alive/MO"
    model = robot_model(declaration("liveliness", component="MO", token=token, grace_ms="0"))
    holder = children(CHILDREN, "token", endpoint, token)
    with Monitor(model) as monitor:
        monitor.setup(session)
        run_until(monitor, "correct_processes(MO)", True, timeout=10, tick=0.01)
        holder.send("undeclare")
        holder.expect("undeclare")
        run_until(monitor, "correct_processes(MO)", False, timeout=10, tick=0.01)
        holder.send("declare")
        holder.expect("declare")
        run_until(monitor, "correct_processes(MO)", True, timeout=10, tick=0.01)
        holder.kill()  # the session dies with the process: the token goes with it
        run_until(monitor, "correct_processes(MO)", False, timeout=15, tick=0.01)


@pytest.mark.live
def test_calls_observer_reports_a_method_no_longer_called(
    listening: tuple[str, object], children: Callable[..., Child]
) -> None:
    endpoint, session = listening
    key = f"test/{uuid.uuid4().hex}/set_velocity"
    model = robot_model(declaration("calls", connection="SetVelocity", key=key, period_ms="200", grace_ms="0"))
    children(CHILDREN, "service", endpoint, key)
    stop = threading.Event()

    def caller() -> None:  # the client side: a query every 20 ms from its own thread
        while not stop.is_set():
            for _reply in session.get(key, timeout=1.0):  # type: ignore[attr-defined]
                pass
            stop.wait(0.02)

    thread = threading.Thread(target=caller)
    with Monitor(model) as monitor:
        monitor.setup(session)
        thread.start()
        try:
            run_until(monitor, "correct(SetVelocity)", True, timeout=15, tick=0.01)
        finally:
            stop.set()
            thread.join(timeout=5)
        run_until(monitor, "correct(SetVelocity)", False, timeout=5, tick=0.01)
        observer = monitor.observers[0]
        assert isinstance(observer, EveryPeriod) and observer.count >= 1


def test_can_observer_reports_a_sender_gone_silent() -> None:
    channel = f"mbd-test-{uuid.uuid4().hex}"
    model = robot_model(
        declaration(
            "can",
            connection="CAN_1",
            interface="virtual",
            channel=channel,
            can_id="0x101",
            period_ms="50",
            grace_ms="0",
        ),
        declaration(
            "can",
            atom="obs_encoder(e)",
            interface="virtual",
            channel=channel,
            can_id="0x102",
            period_ms="50",
            grace_ms="0",
        ),
    )
    stop_101 = threading.Event()
    stop_all = threading.Event()

    def sender() -> None:
        with can.Bus(interface="virtual", channel=channel) as bus:
            while not stop_all.is_set():
                if not stop_101.is_set():
                    bus.send(can.Message(arbitration_id=0x101, data=b"\x01", is_extended_id=False))
                bus.send(can.Message(arbitration_id=0x102, data=b"\x02", is_extended_id=False))
                stop_all.wait(0.01)

    thread = threading.Thread(target=sender)
    with Monitor(model) as monitor:
        monitor.setup(None)
        assert not monitor.disabled
        thread.start()
        try:
            run_until(monitor, "correct(CAN_1)", True, timeout=10, tick=0.005)
            run_until(monitor, "obs_encoder(e)", True, timeout=10, tick=0.005)
            stop_101.set()  # the 0x101 sender goes silent; 0x102 goes on
            run_until(monitor, "correct(CAN_1)", False, timeout=5, tick=0.005)
            assert monitor.values["obs_encoder(e)"] is True
            stop_all.set()
            run_until(monitor, "obs_encoder(e)", False, timeout=5, tick=0.005)
        finally:
            stop_all.set()
            thread.join(timeout=5)
    from mbd.observers.can import BUSES

    assert not BUSES._buses  # the last observer closed the shared bus


@pytest.mark.live
def test_value_observer_grounds_a_predicate_on_live_samples(
    listening: tuple[str, object], children: Callable[..., Child]
) -> None:
    endpoint, session = listening
    key = f"test/{uuid.uuid4().hex}/odometry"
    model = robot_model(
        declaration(
            "value",
            atom="obs_move(v)",
            key=key,
            field="speed",
            threshold="0.1",
            hysteresis="0.05",
            stale_ms="300",
            grace_ms="0",
        )
    )
    with Monitor(model) as monitor:
        monitor.setup(session)
        publisher = children(CHILDREN, "publish", endpoint, key, "20")
        run_until(monitor, "obs_move(v)", True, timeout=15, tick=0.01)
        publisher.kill()
        run_until(monitor, "obs_move(v)", None, timeout=5, tick=0.01)  # stale: unknown


@pytest.mark.live
def test_mbd_observe_prints_json_changes_of_a_live_publisher(tmp_path: Path, children: Callable[..., Child]) -> None:
    endpoint = free_endpoint()
    key = f"test/{uuid.uuid4().hex}/tick"
    model = tmp_path / "tick.xml"
    model.write_text(
        f"""<model name="tick" format="1">
  <component name="TI" processes="1"><output connection="tick"/></component>
  <connection name="tick" kind="event" key="{key}"/>
  <observer kind="periodic" connection="tick" period-ms="100" grace-ms="0"/>
</model>
"""
    )
    children(CHILDREN, "publish", endpoint, key, "50", "listen")
    result = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from mbd.cli.main import main; sys.exit(main())",
            "observe",
            str(model),
            "--connect",
            endpoint,
            "--duration",
            "3",
            "--format",
            "json",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    import json

    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert lines and lines[0]["atom"] == "correct(tick)" and lines[0]["value"] is True
    assert set(lines[0]) == {"at", "atom", "value"}
    assert result.returncode in (0, 1)


@pytest.mark.live
def test_can_observer_on_an_unreachable_socketcand_server_is_disabled_and_reported() -> None:
    port = int(free_endpoint().rsplit(":", 1)[1])  # nobody listens there
    model = robot_model(
        declaration(
            "can",
            9,
            connection="CAN_1",
            interface="socketcand",
            host="127.0.0.1",
            port=str(port),
            channel="vcan0",
            can_id="0x180",
            period_ms="100",
            grace_ms="0",
        ),
        declaration("periodic", 10, connection="MotionDelta", period_ms="100", grace_ms="0"),
    )
    started = time.monotonic()
    with Monitor(model) as monitor:
        monitor.setup(None)
        assert time.monotonic() - started < 5  # not python-can's 10 s of retries
        assert [o.name for o in monitor.disabled] == ["can:correct(CAN_1)"]
        problems = monitor.new_problems()
        assert len(problems) == 1
        assert problems[0].startswith("sam_models/test.xml:9: observer can:correct(CAN_1) raised during setup")
        assert f"no socketcand server at 127.0.0.1:{port}" in problems[0]
        monitor.step()
        assert monitor.values["correct(CAN_1)"] is None
        assert len(monitor.active) == 1  # the other observer goes on
