"""The repair executor with real child processes: order, readiness, budgets, escalation, history."""

from __future__ import annotations

import time

import psutil
import pytest

from mbd.events import Escalation, Event, Repair
from mbd.repair import (
    Budget,
    LaunchSpec,
    LocalProcessControl,
    Readiness,
    RepairExecutor,
    RepairHistory,
    RepairPolicy,
    SafeAction,
    plan_repair,
)
from mbd.testing import MockClock

from . import children
from .helpers import FIGURE_6_4, figure_6_4, make_model, script

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture
def controls():
    made: list[LocalProcessControl] = []
    yield made
    for control in made:
        control.close(timeout=0.3)


def launch(tmp_path, controls, bodies, **kw):
    specs = [
        LaunchSpec(
            name,
            script(tmp_path, name, body) + tuple(args),
            stop_timeout=kw.get("stop_timeout", 0.3),
            ready=kw.get("ready", Readiness.alive(kw.get("alive", 0.1))),
            ready_timeout=kw.get("ready_timeout", 3.0),
        )
        for name, (body, *args) in bodies.items()
    ]
    control = LocalProcessControl(specs)
    controls.append(control)
    return control


def kinds(steps, kind):
    return [e.component for e in steps if e.kind == kind]


def steps_of(reports):
    return [step for report in reports for step in report.steps]


def test_start_order_is_respected_checked_by_start_times(tmp_path, controls):
    starts = tmp_path / "starts.txt"
    model = make_model(["A", "B", "C", "D"], [("B", "A", "strong"), ("C", "B", "strong"), ("D", "A", "weak")])
    control = launch(tmp_path, controls, {n: (children.RECORDS_START, str(starts), n) for n in "ABCD"}, alive=0.15)
    for name in "ABCD":
        control.start(name)
        assert control.wait_ready(name, 5)
    deadline = time.monotonic() + 10
    while len(starts.read_text().splitlines()) < 4 and time.monotonic() < deadline:
        time.sleep(0.02)  # every first start has written its line
    starts.write_text("")
    history = RepairHistory()
    for candidate in plan_repair(model, [["A"], ["D"]]).candidates:
        history.record(candidate, 0, "failed")
    plan = plan_repair(model, [["A"], ["D"]], history)
    assert plan.start_order == ("A", "B", "C", "D")
    assert plan.start_waves == (("A",), ("B", "D"), ("C",))  # B and D start together, after A
    report = RepairExecutor(control).execute(plan)
    events = report.steps
    assert report.outcome == "repaired"
    # stopped in the start waves backwards: C, then D and B together, then A
    assert report.stopped == ["C", "D", "B", "A"] and report.started == ["A", "B", "D", "C"]
    deadline = time.monotonic() + 10
    while len(starts.read_text().splitlines()) < 4 and time.monotonic() < deadline:
        time.sleep(0.02)
    times: dict[str, float] = {}
    for line in starts.read_text().split("\n"):
        if line:
            name, at = line.split()
            times[name] = float(at)
    assert min(times, key=times.__getitem__) == "A" and max(times, key=times.__getitem__) == "C"
    # each started only once what it depends on was ready (events and children share
    # CLOCK_MONOTONIC), and D, which depends on A only, with B, not after C
    ready_at = {e.component: e.at for e in events if e.kind == "ready"}
    for first, second in [("A", "B"), ("A", "D"), ("B", "C")]:
        assert times[second] > ready_at[first]
    started_at = {e.component: e.at for e in events if e.kind == "start"}
    assert started_at["D"] < ready_at["B"]  # B and D came up together
    assert kinds(events, "stop") == ["C", "D", "B", "A"] and kinds(events, "ready") == ["A", "B", "D", "C"]


def test_process_that_exits_at_once_spends_its_budget_and_escalates_exactly_once(tmp_path, controls):
    model = make_model(["X", "Y", "DRIVE"], [("Y", "X", "strong")])
    control = launch(
        tmp_path,
        controls,
        {"X": (children.EXITS_AT_ONCE,), "Y": (children.SLEEPER,), "DRIVE": (children.SLEEPER,)},
        ready=Readiness.by_probe(lambda: False),  # never ready: X exits at once, every time
    )
    drive_pid = control.start("DRIVE").pids[0]
    policy = RepairPolicy(
        budgets={"X": Budget(2, 60.0, "X")},
        safe_actions=(SafeAction("stop", ("DRIVE",)),),
    )
    clock = MockClock(100.0)
    events: list[Event] = []
    history = RepairHistory(tmp_path / "history.json")
    executor = RepairExecutor(control, policy, history, clock, events.append)
    plan = plan_repair(model, [["X"]])
    report = executor.execute(plan)
    assert report.outcome == "escalated" and report.failed == ["X"]
    assert kinds(report.steps, "start") == ["X", "X"]  # first start, one retry: 2 restarts, the third is refused
    assert kinds(report.steps, "retry") == ["X"]
    assert kinds(report.steps, "skipped") == []
    assert "Y" not in report.started  # Y depends on X: not started
    assert "X" not in executor.managed() and "Y" in executor.managed()
    reports = [report]
    for _ in range(3):  # the supervisor tries again: nothing more happens
        clock.now += 1000.0
        again = executor.execute(plan)
        assert again.outcome == "refused"
        reports.append(again)
    escalations = [e for e in events if isinstance(e, Escalation)]
    assert [(e.component, tuple(e.components_acted)) for e in escalations] == [("X", ("DRIVE",))]  # exactly once
    assert kinds(steps_of(reports), "safe-stop") == ["DRIVE"]
    assert kinds(steps_of(reports), "budget-spent") == ["X"]
    assert [e.outcome for e in events if isinstance(e, Repair)] == ["escalated"]
    assert control.status("X").state == "failed"
    assert control.status("DRIVE").state == "stopped" and not psutil.pid_exists(drive_pid)
    # refused repairs did nothing, so they are not attempts
    assert [e.outcome for e in RepairHistory(tmp_path / "history.json").attempts()] == ["escalated"]
    restarted = RepairExecutor(control, policy, RepairHistory(tmp_path / "history.json"), clock)
    assert restarted.failed == ["X"] and "X" not in restarted.managed()  # a supervisor restart does not undo it
    assert restarted.execute(plan).outcome == "refused"
    executor.reset()
    assert executor.execute(plan).outcome == "escalated"  # budgets start afresh; it still exits at once


def test_stack_budget_counts_repairs_over_a_sliding_window(tmp_path, controls):
    model = make_model(["A"], [])
    control = launch(tmp_path, controls, {"A": (children.SLEEPER,)}, alive=0.05)
    clock = MockClock(100.0)
    events: list[Event] = []
    executor = RepairExecutor(control, RepairPolicy(stack_budget=Budget(2, 10.0)), None, clock, events.append)
    plan = plan_repair(model, [["A"]])
    assert executor.execute(plan).outcome == "repaired"
    clock.now += 6
    assert executor.execute(plan).outcome == "repaired"
    clock.now += 5  # the first repair left the window: one more fits
    assert executor.execute(plan).outcome == "repaired"
    clock.now += 1  # two repairs within the last 10 s: the next escalates
    report = executor.execute(plan)
    assert report.outcome == "escalated" and report.failed == ["A"]
    assert [e.component for e in events if isinstance(e, Escalation)] == [""]
    assert "restart budget of the stack spent: 2 restarts within 10 s" in [e.detail for e in report.steps]
    assert executor.escalated and executor.execute(plan).outcome == "refused"


def test_a_start_that_never_becomes_ready_without_a_budget_fails_once_and_skips_dependents(tmp_path, controls):
    model = make_model(["X", "Y"], [("Y", "X", "weak")])
    control = launch(
        tmp_path,
        controls,
        {"X": (children.EXITS_AT_ONCE,), "Y": (children.SLEEPER,)},
        ready=Readiness.by_probe(lambda: False),
    )
    history = RepairHistory()
    history.record(["X"], 0, "failed")
    history.record(["Y"], 0, "failed")
    report = RepairExecutor(control, RepairPolicy()).execute(plan_repair(model, [["X"], ["Y"]], history))
    assert report.outcome == "failed" and report.failed == ["X"]
    assert [e.component for e in report.steps if e.kind == "skipped"] == ["Y"]


def test_an_event_handler_that_raises_does_not_stop_the_repair(tmp_path, controls):
    control = launch(tmp_path, controls, {"A": (children.SLEEPER,)}, alive=0.05)

    def broken(event):
        raise RuntimeError("log full")

    executor = RepairExecutor(control, on_event=broken)
    assert executor.execute(plan_repair(make_model(["A"], []), [["A"]])).outcome == "repaired"
    assert executor.event_errors and isinstance(executor.event_errors[0], RuntimeError)


def test_policy_stop_timeout_is_passed_to_the_process_control(tmp_path, controls):
    flag = tmp_path / "flag"
    control = launch(
        tmp_path,
        controls,
        {"A": (children.IGNORES_SIGTERM, str(flag))},
        stop_timeout=30,
        ready=Readiness.by_probe(flag.exists),
    )
    control.start("A")
    assert control.wait_ready("A", 5)
    flag.unlink()  # the restart becomes ready once the new process ignores SIGTERM too
    policy = RepairPolicy(stop_timeouts={"A": 0.2})
    report = RepairExecutor(control, policy).execute(plan_repair(make_model(["A"], []), [["A"]]))
    assert ("stopped", "A", "killed after 0.2 s") in [(e.kind, e.component, e.detail) for e in report.steps]


@pytest.mark.parametrize(
    "diagnosis, stopped, started",
    [
        (["MO"], ["BE", "MO"], ["MO", "BE"]),
        (["LASER"], ["BE", "GL", "LASER"], ["LASER", "GL", "BE"]),
        (["WM"], ["WM"], ["WM"]),
        # the seed's order is CAN, KI, MO, BE, SO; KI, MO and SO depend only on CAN and
        # start together, then BE, which depends on MO and KI; they stop in the waves
        # backwards: BE, then SO, MO and KI together, then CAN
        (["CAN"], ["BE", "SO", "MO", "KI", "CAN"], ["CAN", "KI", "MO", "SO", "BE"]),
    ],
)
def test_seed_repair_examples_on_the_figure_6_4_robot_with_real_processes(
    tmp_path, controls, diagnosis, stopped, started
):
    model = figure_6_4()
    control = launch(tmp_path, controls, {n: (children.SLEEPER,) for n in FIGURE_6_4}, alive=0.05)
    pids = {}
    for name in FIGURE_6_4:
        pids[name] = control.start(name).pids[0]
    report = RepairExecutor(control).execute(plan_repair(model, [diagnosis]))
    assert report.outcome == "repaired"
    assert report.stopped == stopped and report.started == started
    for name in FIGURE_6_4:
        status = control.status(name)
        assert status.state in ("running", "starting")
        assert (status.pids[0] != pids[name]) == (name in started)  # only the restart set was restarted


def test_a_component_the_process_control_does_not_run_is_left_alone(tmp_path, controls):
    model = make_model(["A", "motor"], [("A", "motor", "strong")])
    control = launch(tmp_path, controls, {"A": (children.SLEEPER,)}, alive=0.05)
    executor = RepairExecutor(control)
    plan = plan_repair(model, [["motor"]], managed=executor.managed())
    assert plan.findings == (("motor",),) and plan.start_order == ("A",)  # A strongly depends on the motor
    report = executor.execute(plan)
    assert report.outcome == "repaired" and report.stopped == ["A"] and report.started == ["A"]
    assert kinds(report.steps, "stop") == ["A"]


def test_a_sigstopped_component_is_stopped_and_restarted_by_the_repair(tmp_path, controls):
    import os
    import signal
    import time

    control = launch(tmp_path, controls, {"A": (children.SLEEPER,)}, alive=0.05, stop_timeout=0.5)
    old = control.start("A").pids[0]
    assert control.wait_ready("A", 5)
    os.killpg(old, signal.SIGSTOP)  # a "deadlock" the crude way: the process lives but does nothing
    deadline = time.monotonic() + 5
    while psutil.Process(old).status() != psutil.STATUS_STOPPED and time.monotonic() < deadline:
        time.sleep(0.01)
    report = RepairExecutor(control).execute(plan_repair(make_model(["A"], []), [["A"]]))
    assert report.outcome == "repaired"
    assert ("stopped", "A", "terminated") in [(e.kind, e.component, e.detail) for e in report.steps]
    assert not psutil.pid_exists(old)
    status = control.status("A")
    assert status.state == "running" and status.pids and status.pids[0] != old
    assert psutil.Process(status.pids[0]).status() != psutil.STATUS_STOPPED


def test_budgets_belong_to_one_stacks_life_and_an_acknowledgement_ends_an_escalation(tmp_path, controls):
    from mbd.events import Acknowledged, RepairRefused

    model = make_model(["A"], [])
    control = launch(tmp_path, controls, {"A": (children.SLEEPER,)})
    control.start("A")
    assert control.wait_ready("A", 5)
    policy = RepairPolicy(stack_budget=Budget(1, 600.0))
    clock = MockClock(100.0)
    path = tmp_path / "history.json"

    def executor(stack, events):
        history = RepairHistory(path, stack=stack)
        return RepairExecutor(control, policy, history, clock, events.append, wall=lambda: 5000.0 + clock.now)

    plan = plan_repair(model, [["A"]])
    events: list[Event] = []
    first = executor("stack-one", events)
    assert first.execute(plan).outcome == "repaired"
    clock.now += 1.0
    assert first.execute(plan).outcome == "escalated"
    clock.now += 1.0
    assert first.execute(plan).outcome == "refused"
    (refused,) = [e for e in events if isinstance(e, RepairRefused)]
    assert refused.budget == "the stack" and list(refused.chosen) == ["A"]
    assert "restart budget of the stack spent: 1 restarts within 600 s" in refused.reason
    assert f"mbd history reset --history {path}" in refused.reason and refused.since == 5000.0 + 101.0
    # a supervisor restarted on the same stack stays escalated and refuses with the reason
    again_events: list[Event] = []
    again = executor("stack-one", again_events)
    assert again.escalated and "restart budget of the stack spent" in again.escalation_reason()
    assert again.execute(plan).outcome == "refused"
    assert [type(e) for e in again_events] == [RepairRefused]
    # a new stack on the same history file has fresh budgets
    other = executor("stack-two", [])
    assert not other.escalated and other.escalation_reason() == ""
    assert other.execute(plan).outcome == "repaired"
    # the operator's acknowledgement (written by another process) ends the first stack's escalation
    RepairHistory(path, stack="stack-one").acknowledge(clock.now, "mbd history reset", "spent")
    clock.now += 1.0
    assert again.execute(plan).outcome == "repaired"
    assert [type(e).__name__ for e in again_events][-3:] == ["Acknowledged", "RepairStarted", "Repair"]
    assert isinstance(again_events[1], Acknowledged) and again_events[1].by == "mbd history reset"
    assert again.escalation_reason() == ""
