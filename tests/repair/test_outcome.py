"""Outcomes, step kinds and process states are enums whose values are what the files hold: a
history, an event log and a launcher answer written before them read the same, and what is
written now is byte for byte what was written then."""

from __future__ import annotations

import json
from pathlib import Path
from typing import cast

from mbd.events import Event, EventLog, Repair, event_to_json, read_events
from mbd.repair import ComponentStatus, RepairExecutor, RepairHistory, RepairPolicy, plan_repair
from mbd.repair.executor import StepKind
from mbd.repair.launcher_protocol import status_from_json, status_to_json
from mbd.repair.outcome import RECORDED_OUTCOMES, Outcome
from mbd.repair.process_control import ProcessState

from .helpers import make_model

#: A history as the supervisor wrote it before the enums (one of each kind, every outcome).
OLD_HISTORY = (
    "\n".join(
        [
            '{"kind": "begin", "attempt": "3f2a", "restart_set": ["BE", "MO"], "stop_order": ["BE", "MO"], '
            '"start_order": ["MO", "BE"], "at": 12.5, "wall": 1765584000.1}',
            *(
                f'{{"kind": "attempt", "attempt": "a{n}", "restart_set": ["BE", "MO"], "at": {12.5 + n}, '
                f'"wall": {1765584000.1 + n}, "outcome": "{outcome}", "detail": "", "stopped": ["BE", "MO"], '
                '"started": ["MO", "BE"], "failed": []}'
                for n, outcome in enumerate(["repaired", "failed", "escalated", "timeout", "error", "completed"])
            ),
            '{"kind": "recovered", "at": 20.0, "wall": 1765584007.6}',
        ]
    )
    + "\n"
)

#: Events as the supervisor wrote them before the enums.
OLD_EVENTS = (
    "\n".join(
        [
            '{"kind": "repair-started", "at": 1765584000.0, "attempt": "a0", "stop_order": ["BE", "MO"], '
            '"start_order": ["MO", "BE"]}',
            '{"kind": "repair", "at": 1765584001.0, "attempt": "a0", "outcome": "repaired", "stopped": ["BE", "MO"], '
            '"started": ["MO", "BE"], "failed": [], "started_at": 1765584000.0, "done_at": 1765584001.0, "detail": ""}',
        ]
    )
    + "\n"
)


class Bookkeeping:
    """A process control of pure bookkeeping (every start comes up)."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self.state = dict.fromkeys(names, ProcessState.RUNNING)

    def components(self) -> tuple[str, ...]:
        return self.names

    def status(self, name: str) -> ComponentStatus:
        return ComponentStatus(name, self.state[name], (1,))

    def statuses(self) -> list[ComponentStatus]:
        return [self.status(n) for n in self.names]

    def ready_timeout(self, name: str) -> float:
        return 1.0

    def start(self, name: str) -> ComponentStatus:
        self.state[name] = ProcessState.STARTING
        return self.status(name)

    def wait_ready(self, name: str, timeout: float) -> bool:
        self.state[name] = ProcessState.RUNNING
        return True

    def stop(self, name: str, timeout: float | None = None) -> ComponentStatus:
        self.state[name] = ProcessState.STOPPED
        return self.status(name)

    def mark_failed(self, name: str, detail: str) -> None:
        self.state[name] = ProcessState.FAILED


def test_an_old_history_reads_with_every_outcome_an_enum(tmp_path: Path) -> None:
    path = tmp_path / "history.jsonl"
    path.write_text(OLD_HISTORY, encoding="utf-8")
    history = RepairHistory(path)
    attempts = [e for e in history.entries if e.kind == "attempt"]
    assert [e.outcome for e in attempts] == ["repaired", "failed", "escalated", "timeout", "error", "completed"]
    assert all(isinstance(e.outcome, Outcome) for e in attempts)
    assert {e.outcome for e in attempts} == RECORDED_OUTCOMES  # every outcome an attempt can have
    assert [json.loads(line) for line in OLD_HISTORY.splitlines()][1:-1] == [e.to_json() for e in attempts]


def test_a_repair_writes_the_history_and_the_events_it_wrote_before(tmp_path: Path) -> None:
    names = ("CAN", "MO", "BE")
    model = make_model(names, [("MO", "CAN", "strong"), ("BE", "MO", "strong")])
    history = RepairHistory(tmp_path / "history.jsonl")
    log = EventLog(tmp_path / "events.jsonl")

    def record(event: Event) -> None:
        log.append(event)

    executor = RepairExecutor(Bookkeeping(names), RepairPolicy(), history, on_event=record)
    report = executor.execute(plan_repair(model, [["MO"]], managed=executor.managed()))
    assert report.outcome is Outcome.REPAIRED
    assert [s.kind for s in report.steps][:2] == [StepKind.STOP, StepKind.STOPPED]
    log.close()
    lines = [json.loads(line) for line in (tmp_path / "history.jsonl").read_text().splitlines()]
    assert lines[-1]["outcome"] == "repaired" and type(lines[-1]["outcome"]) is str
    assert '"outcome":"repaired"' in (tmp_path / "history.jsonl").read_text()
    repair = next(e for e in read_events(tmp_path / "events.jsonl") if isinstance(e, Repair))
    assert repair.outcome == Outcome.REPAIRED and '"outcome": "repaired"' in event_to_json(repair)
    assert RepairHistory(tmp_path / "history.jsonl").entries[-1].outcome is Outcome.REPAIRED


def test_an_old_event_log_reads_the_same(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    path.write_text(OLD_EVENTS, encoding="utf-8")
    events = read_events(path)
    repair = events[1]
    assert isinstance(repair, Repair) and repair.outcome == Outcome.REPAIRED
    assert [json.loads(event_to_json(e)) for e in events] == [json.loads(line) for line in OLD_EVENTS.splitlines()]


def test_a_launcher_status_carries_the_state_as_it_did() -> None:
    old = {
        "component": "MO",
        "state": "running",
        "pids": [7],
        "expected": 1,
        "exit_code": None,
        "detail": "",
        "started_at": 3.0,
    }
    status = status_from_json(old)
    assert status.state is ProcessState.RUNNING and status.healthy
    assert status_to_json(status) == old and json.dumps(status_to_json(status)) == json.dumps(old)
    assert {s.value for s in ProcessState} == {"running", "stopped", "starting", "exited", "failed"}
    assert (
        ComponentStatus("MO", cast(ProcessState, "exited")).state is ProcessState.EXITED
    )  # the value is taken for the state


def test_the_step_kinds_are_the_ones_reports_always_had() -> None:
    assert {k.value for k in StepKind} == {
        "stop",
        "stopped",
        "start",
        "ready",
        "not-ready",
        "retry",
        "skipped",
        "action",
        "budget-spent",
        "safe-stop",
        "safe-stopped",
        "failed",
        "timeout",
        "error",
        "recover",
        "refused",
    }
    assert f"{StepKind.SAFE_STOPPED}" == "safe-stopped" and str(Outcome.ESCALATED) == "escalated"
