"""The supervisor's loop and its collaborators: a repair is carried out once whatever it raises,
the loop never waits for the process control, and every thread it starts ends with it."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import pytest

import mbd
from mbd.events import Event
from mbd.repair import ComponentStatus, RepairExecutor, RepairHistory, RepairPolicy
from mbd.repair.process_control import ProcessState
from mbd.supervision import EventKind, EventLog, run_supervisor
from mbd.supervision.loop import SupervisorLoop
from mbd.supervision.supervisor import Phase, Supervisor

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
ROBOT = mbd.load_model(MODELS / "robot.xml")
CONNECTIONS = [
    "CAN_1",
    "CAN_2",
    "CAN_3",
    "LaserScan",
    "MotionDelta",
    "SonarData",
    "KickerStatus",
    "ObjectMeasurement",
    "GoalPosition",
    "WorldState",
    "DriveCall",
    "KickCall",
    "ActionCall",
]
ATOMS = [f"correct({c})" for c in CONNECTIONS]
#: Most turns of the loop a test takes (each a fake second's tenth): a bound, never a timing.
TURNS = 2000


@dataclass
class Change:
    atom: str
    value: bool | None


class Source:
    """Every atom correct at first, MotionDelta false from ``fault_at`` (a deadlocked MO)."""

    def __init__(self, fault_at: float = 1.0) -> None:
        self.fault_at = fault_at
        self.sent: dict[str, bool] = {}

    def picture(self, now: float) -> dict[str, bool]:
        return {atom: not (atom == "correct(MotionDelta)" and now >= self.fault_at) for atom in ATOMS}

    def step(self, now: float | None = None) -> Sequence[Any]:
        picture = self.picture(0.0 if now is None else now)
        changes = [Change(a, v) for a, v in picture.items() if self.sent.get(a) is not v]
        self.sent = picture
        return changes

    def known(self) -> Mapping[str, bool]:
        return dict(self.sent)

    def settle_times(self) -> Mapping[str, float]:
        return {atom: 0.5 for atom in ATOMS}

    def shutdown(self) -> None:
        pass


class Control:
    """A process control of pure bookkeeping; ``start`` raises TypeError (a bug inside a repair,
    after its stops) when ``broken_start``, ``components`` waits for ``released`` when ``blocking``."""

    def __init__(self, *, broken_start: bool = False, blocking: bool = False) -> None:
        self.names = tuple(ROBOT.components)
        self.state = {n: ProcessState.RUNNING for n in self.names}
        self.broken_start = broken_start
        self.released = threading.Event()
        if not blocking:
            self.released.set()
        self.calls: list[tuple[str, str]] = []

    def components(self) -> Sequence[str]:
        self.released.wait()  # a launcher that takes its time to answer
        return self.names

    def status(self, name: str) -> ComponentStatus:
        return ComponentStatus(name, self.state[name], (1,))

    def statuses(self) -> Sequence[ComponentStatus]:
        return [self.status(n) for n in self.names]

    def ready_timeout(self, name: str) -> float:
        return 2.0

    def start(self, name: str) -> ComponentStatus:
        self.calls.append(("start", name))
        if self.broken_start:
            raise TypeError("start() got an unexpected keyword argument")
        self.state[name] = ProcessState.STARTING
        return self.status(name)

    def wait_ready(self, name: str, timeout: float) -> bool:
        self.state[name] = ProcessState.RUNNING
        return True

    def stop(self, name: str, timeout: float | None = None) -> ComponentStatus:
        self.calls.append(("stop", name))
        self.state[name] = ProcessState.STOPPED
        return self.status(name)

    def mark_failed(self, name: str, detail: str) -> None:
        self.state[name] = ProcessState.FAILED


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _loop(
    control: Control, tmp_path: Path, clock: Clock
) -> tuple[SupervisorLoop, EventLog, RepairHistory, RepairExecutor]:
    log = EventLog()
    history = RepairHistory(tmp_path / "history.jsonl")

    def record(event: Event) -> None:
        log.append(event)

    executor = RepairExecutor(control, RepairPolicy(), history, on_event=record, recovery_timeout=5.0)
    supervisor = Supervisor(
        ROBOT,
        emit=log.append,
        history=history,
        managed=executor.managed,
        stable=2.0,
        settle_for=1.0,
        refusal=executor.refusal,
    )
    source = Source()
    loop = SupervisorLoop(supervisor, source, log, executor=executor, control=control, clock=clock, history=history)
    return loop, log, history, executor


def _turn_until(loop: SupervisorLoop, clock: Clock, done: Any) -> None:
    """Step the loop a tenth of a fake second at a time until ``done()`` (at most TURNS turns)."""
    for _ in range(TURNS):
        if done():
            return
        clock.now += 0.1
        loop.step(clock.now)
        time.sleep(0.005)  # the repair worker's turn
    raise AssertionError("the loop did not get there within its turns")


def test_a_type_error_raised_inside_a_repair_after_its_stops_runs_the_repair_once(tmp_path: Path) -> None:
    control = Control(broken_start=True)
    clock = Clock()
    loop, log, history, executor = _loop(control, tmp_path, clock)
    try:
        _turn_until(
            loop,
            clock,
            lambda: (
                any(e.KIND is EventKind.REPAIR for e in log.events()) and loop.supervisor.phase is not Phase.REPAIRING
            ),
        )
    finally:
        loop.close()
        executor.close()
    repairs = log.events(EventKind.REPAIR)
    assert len(repairs) == 1 and repairs[0].outcome == "error"  # type: ignore[attr-defined]
    assert "TypeError" in repairs[0].detail  # type: ignore[attr-defined]
    history.reload()
    attempts = [e for e in history.entries if e.kind == "attempt"]
    assert len(attempts) == 1 and attempts[0].outcome == "error"
    stops = [name for call, name in control.calls if call == "stop"]
    assert stops and len(stops) == len(set(stops))  # every component stopped once: no second stop


def test_the_loop_never_waits_for_a_process_control_that_does_not_answer(tmp_path: Path) -> None:
    control = Control(blocking=True)
    clock = Clock()
    loop, log, history, executor = _loop(control, tmp_path, clock)
    executor.refresh_managed(period=0.05)  # its own thread waits for the control, the loop never does
    turned = threading.Event()

    def turns() -> None:
        for _ in range(60):  # past the fault and its stable window: a plan is due
            clock.now += 0.1
            loop.step(clock.now)
        turned.set()

    stepping = threading.Thread(target=turns, name="test-turns", daemon=True)
    try:
        stepping.start()
        stepping.join(60.0)
        assert turned.is_set() and not control.released.is_set()  # done while the control still hangs
        assert any(e.KIND is EventKind.DIAGNOSIS for e in log.events())  # diagnosed all the same
        assert control.calls == [] and not log.events(EventKind.REPAIR_STARTED)  # not repaired blindly
        control.released.set()  # the launcher answers: the plan is made and carried out
        _turn_until(loop, clock, lambda: bool(log.events(EventKind.REPAIR)))
        assert log.events(EventKind.REPAIR)[0].outcome == "repaired"  # type: ignore[attr-defined]
    finally:
        control.released.set()
        loop.close()
        executor.close()


def _python_threads() -> set[threading.Thread]:
    return set(threading.enumerate())


def test_a_supervisor_leaves_no_thread_behind_when_it_closes(tmp_path: Path) -> None:
    control = Control()
    before = _python_threads()
    stop = threading.Event()
    log = run_supervisor(
        ROBOT,
        Source(fault_at=0.5),
        control,
        events=tmp_path / "events.jsonl",
        history=tmp_path / "history.jsonl",
        stable=0.5,
        duration=4.0,
        stop=stop,
    )
    assert log.events(EventKind.REPAIR), "the run repaired nothing: no repair thread was tried"
    left = {t for t in _python_threads() - before if t.is_alive()}
    assert left == set(), f"threads still running: {sorted(t.name for t in left)}"


@pytest.mark.live
def test_a_supervisor_on_zenoh_leaves_no_thread_behind_when_it_closes(tmp_path: Path) -> None:
    from mbd.observers.session import open_session

    session = open_session()
    try:
        control = Control()
        before = _python_threads()
        log = run_supervisor(
            ROBOT,
            Source(fault_at=0.5),
            control,
            events=tmp_path / "events.jsonl",
            history=tmp_path / "history.jsonl",
            stable=0.5,
            duration=4.0,
            session=session,
            stop=threading.Event(),
        )
        assert log.events(EventKind.REPAIR)
        left = {t for t in _python_threads() - before if t.is_alive()}
        assert left == set(), f"threads still running: {sorted(t.name for t in left)}"
    finally:
        session.close()
