"""Isolation of a repair: a deadline of its own, control errors recorded and undone, an interrupted
repair completed by the next executor, restart storms bounded by the default budget."""

from __future__ import annotations

import threading
import time

import psutil
import pytest

from mbd.errors import LauncherError
from mbd.events import Escalation, Event, Repair, RepairStarted
from mbd.repair import (
    DEFAULT_BUDGET,
    ComponentStatus,
    LaunchSpec,
    LocalProcessControl,
    Readiness,
    RepairExecutor,
    RepairHistory,
    RepairPolicy,
    parse_policy,
    plan_repair,
)
from mbd.repair.executor import StepKind
from mbd.repair.process_control import ProcessState
from mbd.testing import MockClock

from . import children
from .helpers import make_model, script


class ScriptedControl:
    """A process control of pure bookkeeping whose calls can hang or raise (a unit-test double)."""

    def __init__(self, names, hang_stop=(), fail_start=()) -> None:
        self.names = tuple(names)
        self.state = {n: "running" for n in names}
        self.hang_stop = set(hang_stop)
        self.fail_start = dict.fromkeys(fail_start, 1)
        self.calls: list[tuple[str, str]] = []
        self.release = threading.Event()

    def components(self):
        return self.names

    def status(self, name):
        return ComponentStatus(name, ProcessState(self.state[name]))

    def statuses(self):
        return [self.status(n) for n in self.names]

    def ready_timeout(self, name):
        return 5.0

    def start(self, name):
        self.calls.append(("start", name))
        if self.fail_start.get(name, 0) > 0:
            self.fail_start[name] -= 1
            raise LauncherError(f"launcher: cannot start {name}")
        self.state[name] = "starting"
        return self.status(name)

    def wait_ready(self, name, timeout):
        self.state[name] = "running"
        return True

    def stop(self, name, timeout=None):
        self.calls.append(("stop", name))
        if name in self.hang_stop:
            self.release.wait(60)  # a launcher that never answers
        self.state[name] = "stopped"
        return self.status(name)

    def mark_failed(self, name, detail):
        self.state[name] = "failed"


MODEL = make_model(["A", "B", "C"], [("B", "A", "strong"), ("C", "B", "strong")])


def test_a_hung_control_call_ends_the_repair_at_its_deadline_and_the_stopped_are_started_again(tmp_path):
    control = ScriptedControl("ABC", hang_stop={"A"})
    clock = MockClock(step=1.0)  # one second passes at every reading
    history = RepairHistory(tmp_path / "history.jsonl")
    events: list[Event] = []
    executor = RepairExecutor(control, RepairPolicy(), history, clock, events.append, recovery_timeout=20)
    plan = plan_repair(MODEL, [["A"]])
    assert plan.stop_order == ("C", "B", "A")
    began = time.monotonic()
    report = executor.execute(plan, deadline=clock() + 30)
    control.release.set()
    assert time.monotonic() - began < 10  # 30 fake seconds, not 10,000
    assert report.outcome == "timeout" and "stop A" in report.detail
    assert report.stopped == ["C", "B"] and report.started == ["B", "C"]  # started again, in order
    assert control.state["B"] == control.state["C"] == "running"
    (entry,) = RepairHistory(tmp_path / "history.jsonl").attempts()
    assert entry.outcome == "timeout" and entry.started == ("B", "C")
    assert [type(e) for e in events] == [RepairStarted, Repair]
    assert isinstance(events[1], Repair) and events[1].outcome == "timeout"


def test_an_error_of_the_process_control_is_recorded_and_the_stopped_are_started_again(tmp_path):
    control = ScriptedControl("ABC", fail_start={"A"})
    history = RepairHistory(tmp_path / "history.jsonl")
    report = RepairExecutor(control, RepairPolicy(), history).execute(plan_repair(MODEL, [["A"]]))
    assert report.outcome == "error" and "cannot start A" in report.detail
    assert report.stopped == ["C", "B", "A"] and report.started == ["A", "B", "C"]
    assert all(state == "running" for state in control.state.values())
    (entry,) = RepairHistory(tmp_path / "history.jsonl").attempts()
    assert entry.outcome == "error" and "cannot start A" in entry.detail


def test_a_repair_is_in_the_history_before_its_first_stop(tmp_path):
    path = tmp_path / "history.jsonl"
    seen = []

    class Watching(ScriptedControl):
        def stop(self, name, timeout=None):
            seen.append([e.kind for e in RepairHistory(path).entries])
            return super().stop(name, timeout)

    RepairExecutor(Watching("ABC"), RepairPolicy(), RepairHistory(path)).execute(plan_repair(MODEL, [["B"]]))
    assert seen[0] == ["begin"]
    assert [e.kind for e in RepairHistory(path).entries] == ["begin", "attempt"]


def _launch(tmp_path, names, body=children.SLEEPER, alive=0.05):
    specs = [
        LaunchSpec(n, script(tmp_path, n, body), stop_timeout=0.3, ready=Readiness.alive(alive), ready_timeout=3.0)
        for n in names
    ]
    return LocalProcessControl(specs)


@pytest.mark.live
def test_a_restart_interrupted_half_way_is_completed_by_the_next_executor_and_never_repeated(tmp_path):
    path = tmp_path / "history.jsonl"
    with _launch(tmp_path, "ABC") as control:
        for name in "ABC":
            control.start(name)
            assert control.wait_ready(name, 5)
        plan = plan_repair(MODEL, [["B"]])
        # what a supervisor killed after its second stop leaves: the attempt begun, B and C stopped
        RepairHistory(path).begin("k1", plan.chosen, plan.stop_order, plan.start_order, time.monotonic())
        control.stop("C")
        control.stop("B")
        untouched = control.status("A").pids
        events: list[Event] = []
        executor = RepairExecutor(control, parse_policy(MODEL), RepairHistory(path), on_event=events.append)
        report = executor.resume()
        assert report is not None and report.outcome == "completed" and report.attempt == "k1"
        assert report.started == ["B", "C"] and report.stopped == []
        assert all(control.status(n).state == "running" for n in "ABC")
        assert control.status("A").pids == untouched  # never stopped by the resume
        assert executor.resume() is None  # done once: never repeated
        assert RepairExecutor(control, history=RepairHistory(path)).resume() is None
        assert [type(e) for e in events] == [RepairStarted, Repair]
        assert isinstance(events[1], Repair) and events[1].outcome == "completed"
        history = RepairHistory(path)
        assert [(e.kind, e.attempt, e.outcome) for e in history.entries] == [
            ("begin", "k1", ""),
            ("attempt", "k1", "completed"),
        ]
        assert history.was_tried(plan.chosen)  # the next plan passes over it
        assert executor.untried(plan.candidates) == ()


@pytest.mark.live
def test_a_component_the_interrupted_attempt_already_restarted_is_reported_started_not_started_again(tmp_path):
    path = tmp_path / "history.jsonl"
    with _launch(tmp_path, "ABC") as control:
        for name in "ABC":
            control.start(name)
            assert control.wait_ready(name, 5)
        plan = plan_repair(MODEL, [["B"]])
        # a supervisor killed after it had stopped and started C again, with B still stopped
        RepairHistory(path).begin("k2", plan.chosen, plan.stop_order, plan.start_order, time.monotonic())
        control.stop("C")
        control.stop("B")
        control.start("C")
        assert control.wait_ready("C", 5)
        restarted = control.status("C").pids
        report = RepairExecutor(control, parse_policy(MODEL), RepairHistory(path)).resume()
        assert report is not None and report.outcome == "completed"
        assert sorted(report.started) == ["B", "C"]  # C was started within this attempt
        assert control.status("C").pids == restarted  # and not a second time


@pytest.mark.live
def test_a_restart_storm_is_bounded_by_the_default_budget_and_escalated_once_while_the_rest_runs(tmp_path):
    model = make_model(["X", "Y", "Z"], [("Y", "X", "strong")])  # no <repair>: the default budget
    policy = parse_policy(model)
    budget = policy.budget("X")
    assert budget is not None and budget.restarts == DEFAULT_BUDGET.restarts
    specs = [
        LaunchSpec(
            "X",
            script(tmp_path, "X", children.EXITS_AT_ONCE),
            stop_timeout=0.3,
            ready=Readiness.by_probe(lambda: False),
            ready_timeout=1.0,
        ),  # crashes at start, every time
        *[
            LaunchSpec(
                n,
                script(tmp_path, n, children.SLEEPER),
                stop_timeout=0.3,
                ready=Readiness.alive(0.05),
                ready_timeout=3.0,
            )
            for n in "YZ"
        ],
    ]
    events: list[Event] = []
    with LocalProcessControl(specs) as control:
        for name in "YZ":
            control.start(name)
            assert control.wait_ready(name, 5)
        bystander = control.status("Z").pids
        executor = RepairExecutor(control, policy, RepairHistory(tmp_path / "h.jsonl"), on_event=events.append)
        findings = []
        for _ in range(6):  # the supervisor keeps diagnosing {X}
            plan = plan_repair(model, [["X"]], managed=executor.managed())
            if plan.empty:
                findings.append(plan.findings)
                continue
            executor.execute(plan)
        starts = [e for e in events if isinstance(e, RepairStarted)]
        escalations = [e for e in events if isinstance(e, Escalation)]
        repairs = [e for e in events if isinstance(e, Repair)]
        assert len(starts) == 1 and [r.outcome for r in repairs] == ["escalated"]
        assert [(e.component, e.safe_action) for e in escalations] == [("X", "stop-restart-set")]  # exactly once
        assert findings == [(("X",),)] * 5  # then reported, not restarted
        assert "restarts within 300 s" in escalations[0].detail
        assert control.status("X").state == "failed"
        assert control.status("Z").pids == bystander and control.status("Z").state == "running"
        assert "Y" in escalations[0].components_acted and control.status("Y").state == "stopped"


@pytest.mark.live
def test_the_storms_restarts_stay_within_the_budget(tmp_path):
    model = make_model(["X"], [])
    specs = [
        LaunchSpec(
            "X",
            script(tmp_path, "X", children.EXITS_AT_ONCE),
            stop_timeout=0.3,
            ready=Readiness.by_probe(lambda: False),
            ready_timeout=1.0,
        )
    ]
    with LocalProcessControl(specs) as control:
        pids: set[int] = set()
        original = control.start

        def counting_start(name):
            status = original(name)
            pids.update(status.pids)
            return status

        control.start = counting_start  # type: ignore[method-assign]
        executor = RepairExecutor(control, parse_policy(model))
        report = executor.execute(plan_repair(model, [["X"]], managed=executor.managed()))
        assert report.outcome == "escalated"
        assert [s.kind for s in report.steps].count(StepKind.START) == DEFAULT_BUDGET.restarts
        assert len(pids) <= DEFAULT_BUDGET.restarts
        assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)


def test_the_default_deadline_covers_the_plans_timeouts():
    executor = RepairExecutor(ScriptedControl("ABC"), RepairPolicy())
    plan = plan_repair(MODEL, [["A"]])
    assert executor.default_deadline(plan) >= 3 * 5.0 + 3 * 10.0
