"""The launcher protocol over real Zenoh on loopback: a remote repair behaves as a local one,
bad requests are answered with an error and never stop the launcher, hardware actions are queries."""

from __future__ import annotations

import json
import threading
import time
from typing import Iterator

import pytest
import zenoh

from mbd.errors import LauncherError, RepairError, StackError, StackUnavailableError, UsageError
from mbd.events import Action, Event, Repair, RepairStarted
from mbd.observers.session import free_endpoint, open_session
from mbd.repair import (
    LaunchSpec,
    LocalProcessControl,
    ProcessControl,
    Readiness,
    RepairExecutor,
    RepairHistory,
    RepairPolicy,
    plan_repair,
)
from mbd.repair.launcher_protocol import MAX_REQUEST_BYTES
from mbd.repair.zenoh_control import ZenohProcessControl, ask
from mbd.repair.zenoh_server import ProcessControlServer

from . import children
from .helpers import figure_6_4, make_model, script

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

NAMES = ("CAN", "MO", "BE", "WM")


@pytest.fixture
def launcher(tmp_path) -> Iterator[tuple[LocalProcessControl, zenoh.Session, str]]:
    endpoint = free_endpoint()
    router = open_session(listen=[endpoint])
    specs = [
        LaunchSpec(
            n, script(tmp_path, n, children.SLEEPER), stop_timeout=0.5, ready=Readiness.alive(0.05), ready_timeout=3.0
        )
        for n in NAMES
    ]
    control = LocalProcessControl(specs)
    for name in NAMES:
        control.start(name)
        assert control.wait_ready(name, 5)
    server = ProcessControlServer(router, control, prefix="test/launcher")
    try:
        yield control, router, endpoint
    finally:
        server.close()
        control.close(timeout=0.3)
        router.close()


@pytest.fixture
def client(launcher) -> Iterator[zenoh.Session]:
    session = open_session(connect=[launcher[2]])
    time.sleep(0.3)  # the queryables are discovered
    try:
        yield session
    finally:
        session.close()


def _model():
    return make_model(NAMES, [("MO", "CAN", "strong"), ("BE", "MO", "strong"), ("WM", "MO", "weak")])


def test_a_repair_through_the_zenoh_control_does_what_the_local_one_does(launcher, client):
    local, _, _ = launcher
    remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
    assert isinstance(remote, ProcessControl)
    assert tuple(remote.components()) == NAMES
    assert [s.component for s in remote.statuses()] == list(NAMES)
    assert remote.ready_timeout("MO") == 3.0
    before = {n: local.status(n).pids for n in NAMES}
    plan = plan_repair(_model(), [["MO"]])
    remote_report = RepairExecutor(remote, RepairPolicy()).execute(plan)
    after = {n: local.status(n).pids for n in NAMES}
    local_report = RepairExecutor(local, RepairPolicy()).execute(plan)
    assert remote_report.outcome == local_report.outcome == "repaired"
    assert remote_report.stopped == local_report.stopped == ["BE", "MO"]
    assert remote_report.started == local_report.started == ["MO", "BE"]
    assert [(s.kind, s.component) for s in remote_report.steps] == [(s.kind, s.component) for s in local_report.steps]
    assert {n for n in NAMES if after[n] != before[n]} == {"MO", "BE"}
    remote.mark_failed("WM", "given up")
    marked = remote.status("WM")  # its processes run: the state follows them, the mark is said
    assert marked.state == "running" and "marked failed (given up)" in marked.detail
    remote.stop("WM")
    assert remote.status("WM").state == "failed"  # given up on and not running


@pytest.mark.parametrize(
    "payload, message",
    [
        (b"[" * 100_000, "over the limit of"),
        (b"[" * 1000, "nests deeper"),
        (b"[]", "JSON object"),
        (b"\xff\xfe", "not UTF-8"),
        (b'{"component": "NOPE"}', "unknown component"),
        (b'{"component": "MO", "timeout": NaN}', "NaN"),
        (b'{"component": "MO", "timeout": 1e9}', "between 0 and"),
        (b'{"component": ["MO"]}', "unknown component"),
    ],
)
def test_a_bad_request_is_answered_with_an_error_and_the_launcher_keeps_working(launcher, client, payload, message):
    op = "wait_ready" if b"timeout" in payload else "status"
    answers = []
    for reply in client.get(f"test/launcher/{op}", payload=payload, timeout=5.0):
        assert reply.ok is not None
        answers.append(json.loads(reply.ok.payload.to_bytes()))
    assert len(answers) == 1 and message in answers[0]["error"]
    assert len(payload) <= MAX_REQUEST_BYTES or "over the limit" in answers[0]["error"]
    remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
    assert remote.status("MO").state == "running"  # still answering
    assert remote.wait_ready("MO", 1.0)


def test_status_is_answered_while_the_worker_waits_and_a_full_queue_is_refused(launcher, client):
    remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
    remote.stop("WM")
    waiting = threading.Thread(target=remote.wait_ready, args=("WM", 3.0))  # WM is stopped: waits 0 s... or 3
    remote.start("WM")
    waiting.start()
    started = time.monotonic()
    assert remote.status("CAN").state == "running"
    assert time.monotonic() - started < 2.0
    waiting.join()
    replies = [
        client.get("test/launcher/wait_ready", payload=json.dumps({"component": "MO", "timeout": 0.2}), timeout=30.0)
        for _ in range(120)
    ]
    answers = [json.loads(r.ok.payload.to_bytes()) for handler in replies for r in handler if r.ok is not None]
    assert len(answers) == 120
    assert any("busy" in a.get("error", "") for a in answers) and any(a.get("ready") is True for a in answers)


def test_a_launcher_that_does_not_answer_is_unavailable_within_the_call_time(client):
    remote = ZenohProcessControl(client, prefix="nobody/here", timeout=0.5)
    started = time.monotonic()
    with pytest.raises(StackUnavailableError, match="nobody answered"):
        remote.components()
    assert time.monotonic() - started < 3.0
    with pytest.raises(UsageError):  # the caller's mistake, not the system's
        ask(client, "nobody/here/x", {}, float("nan"))


def test_a_launchers_error_answer_is_the_running_systems_failure_not_bad_input(launcher, client):
    remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
    with pytest.raises(LauncherError, match="unknown component") as refused:
        remote.status("nobody")
    assert isinstance(refused.value, StackError) and not isinstance(refused.value, RepairError)
    assert refused.value.exit_status == 4  # docs/contracts.md: the running system fails


def test_a_hardware_action_is_a_zenoh_query_carried_out_by_the_executor(launcher, client):
    _, router, _ = launcher
    asked = []

    def on_query(query: zenoh.Query) -> None:
        asked.append(json.loads(query.payload.to_bytes()) if query.payload is not None else {})
        query.reply(query.key_expr, json.dumps({"ok": True}))
        query.drop()

    queryable = router.declare_queryable("test/motion/reset_encoders", on_query)
    try:
        model = figure_6_4()
        from mbd.models.model import Component, Declaration, Location

        model.components["w"] = Component(name="w", type="encoder")
        model.components["m"] = Component(name="m", type="motor")
        where = Location("test.xml", 9)
        model.declarations.append(
            Declaration(
                "repair",
                {},
                (
                    Declaration(
                        "action",
                        {
                            "type": "encoder",
                            "name": "reset-encoders",
                            "kind": "query",
                            "key": "test/motion/reset_encoders",
                            "payload": '{"why": "hung"}',
                        },
                        (),
                        "",
                        where,
                    ),
                    Declaration(
                        "action",
                        {"type": "motor", "kind": "query", "key": "test/motion/none", "timeout-s": "0.5"},
                        (),
                        "",
                        where,
                    ),
                ),
                "",
                where,
            )
        )
        remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
        events: list[Event] = []
        history = RepairHistory()
        executor = RepairExecutor(remote, RepairPolicy(), history, on_event=events.append)
        plan = plan_repair(model, [["w"]], managed=executor.managed())
        report = executor.execute(plan)
        assert report.outcome == "repaired" and report.stopped == [] and asked == [{"why": "hung"}]
        assert [(type(e), getattr(e, "outcome", "")) for e in events] == [
            (RepairStarted, ""),
            (Action, "done"),
            (Repair, "repaired"),
        ]
        assert isinstance(events[1], Action) and events[1].component == "w" and events[1].action == "reset-encoders"
        failing = executor.execute(plan_repair(model, [["m"]], managed=executor.managed()))
        assert failing.outcome == "failed" and failing.failed == ["m"]
        assert [e.outcome for e in events if isinstance(e, Action)] == ["done", "failed"]
    finally:
        queryable.undeclare()


def test_several_components_are_stopped_in_one_request_and_a_bad_list_is_refused(launcher, client):
    local, _, _ = launcher
    remote = ZenohProcessControl(client, prefix="test/launcher", timeout=5.0)
    statuses = remote.stop_many(["BE", "WM"], [1.0, None])
    assert [(s.component, s.state) for s in statuses] == [("BE", "stopped"), ("WM", "stopped")]
    assert local.status("BE").state == local.status("WM").state == "stopped"
    assert local.status("MO").state == "running"
    for request, message in (
        (b'{"components": ["BE", "NOPE"]}', "unknown component"),
        (b'{"components": []}', "unknown component"),
        (b'{"components": ["BE"], "timeouts": [1, 2]}', "one number"),
        (b'{"components": ["BE"], "timeouts": [1e9]}', "between 0 and"),
    ):
        replies = list(client.get("test/launcher/stop", payload=request, timeout=5.0))
        answer = json.loads(replies[0].ok.payload.to_bytes())
        assert message in answer["error"], (request, answer)
