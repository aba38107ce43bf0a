"""Malformed, oversized and flooding requests on the real stack's control plane (Zenoh on loopback).

Each test sends what an attacker or a clumsy user would, then checks that the
target answered with an error and still works: the same process, answering the
next good request.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time
from typing import Iterator

import pytest
import zenoh

from mbd.errors import UsageError
from mbd.observers.session import free_endpoint, open_session
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.faults import inject
from mbd.robot.keys import CALL_KEYS, SIMULATION_ENV, alive_key, fault_key
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.services.base import MAX_SPAWN
from mbd.robot.transport import open_router
from mbd.rpc import MAX_REQUEST_BYTES, BadRequest, RequestError, RequestServer, call

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


@pytest.fixture(scope="module")
def shared_stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    """One stack for the module, given time to come up on a loaded machine."""
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path_factory.mktemp("logs"))
    running.start(timeout=240.0)
    try:
        yield running
    finally:
        running.stop()


@pytest.fixture
def stack_session(shared_stack: Stack) -> Iterator[zenoh.Session]:
    """The stack's own identity: the one that may call the services' methods."""
    opened = open_session(connect=[shared_stack.endpoint], role="stack")
    try:
        yield opened
    finally:
        opened.close()


@pytest.fixture
def session(shared_stack: Stack) -> Iterator[zenoh.Session]:
    opened = open_session(connect=[shared_stack.endpoint], role="supervisor")
    try:
        yield opened
    finally:
        opened.close()


def raw(session: zenoh.Session, key: str, payload: bytes, timeout: float = 5.0) -> list[tuple[str, dict[str, object]]]:
    """Every answer to one raw payload: ("ok" | "err", the decoded object)."""
    answers: list[tuple[str, dict[str, object]]] = []
    for reply in session.get(key, payload=payload, timeout=timeout):
        if reply.ok is not None:
            answers.append(("ok", json.loads(reply.ok.payload.to_bytes())))
        elif reply.err is not None:
            answers.append(("err", json.loads(reply.err.payload.to_bytes())))
    return answers


def assert_refused(answers: list[tuple[str, dict[str, object]]], words: str) -> None:
    """One answer, and it is the stack's error shape ``{"error": "<one line>"}`` holding ``words``."""
    assert len(answers) == 1, answers
    kind, body = answers[0]
    assert kind == "ok" and words in str(body["error"]), answers
    assert "\n" not in str(body["error"])


def pids(stack: Stack, component: str) -> tuple[int, ...]:
    assert stack.control is not None
    return stack.control.status(component).pids


def test_a_hundred_thousand_brackets_to_launcher_status_are_refused_and_the_launcher_answers_after(
    shared_stack: Stack, session: zenoh.Session
) -> None:
    assert_refused(raw(session, "robot/launcher/status", b"[" * 100_000), "bytes")
    assert_refused(raw(session, "robot/launcher/status", b"[" * 4000), "nests deeper")
    assert_refused(raw(session, "robot/launcher/status", b"[]"), "JSON object")
    assert_refused(raw(session, "robot/launcher/status", b'{"component": 5}'), "unknown component")
    assert_refused(raw(session, "robot/launcher/status", b'{"component": "NOPE"}'), "NOPE")
    remote = ZenohProcessControl(session, timeout=5.0)
    assert remote.status("MO").state == "running"
    assert_refused(raw(session, "robot/launcher/wait_ready", b'{"component": "MO", "timeout": NaN}'), "")
    assert_refused(raw(session, "robot/launcher/wait_ready", b'{"component": "MO", "timeout": 1e9}'), "")
    assert_refused(raw(session, "robot/launcher/stop", b'{"component": ["MO"]}'), "unknown component")
    assert remote.wait_ready("MO", 1.0) is True


def test_an_empty_list_to_motion_drive_is_refused_and_mo_keeps_running(
    shared_stack: Stack, stack_session: zenoh.Session
) -> None:
    session = stack_session
    before = pids(shared_stack, "MO")
    assert_refused(raw(session, CALL_KEYS["DriveCommand"], b"[]"), "JSON object")
    assert_refused(raw(session, CALL_KEYS["DriveCommand"], b'{"vx": "fast"}'), "must be a number")
    assert_refused(raw(session, CALL_KEYS["DriveCommand"], b'{"vx": 1e400}'), "out of range")
    time.sleep(0.5)
    assert pids(shared_stack, "MO") == before
    assert call(session, CALL_KEYS["DriveCommand"], {"vx": 0.0}, 3.0) == {"ok": True}


def test_deep_json_to_the_simulators_fault_hook_is_refused_and_the_simulator_runs_on(
    shared_stack: Stack, session: zenoh.Session
) -> None:
    assert shared_stack.sim is not None
    deep = b'{"kind": ' + b"[" * 5000 + b"]" * 5000 + b"}"
    assert_refused(raw(session, fault_key("sim"), deep), "nests")
    assert_refused(raw(session, fault_key("sim"), b'{"kind": "blocked", "on": "yes"}'), "true or false")
    assert_refused(raw(session, fault_key("sim"), b'{"kind": "melt"}'), "unknown hardware fault")
    assert shared_stack.sim.poll() is None
    answer = call(session, fault_key("sim"), {"kind": "clear"}, 3.0)
    assert answer["ok"] is True


def test_an_empty_list_to_ki_fault_hook_is_refused_and_the_fault_thread_answers_after(
    shared_stack: Stack, session: zenoh.Session
) -> None:
    before = pids(shared_stack, "KI")
    assert_refused(raw(session, fault_key("KI"), b"[]"), "JSON object")
    assert_refused(raw(session, fault_key("KI"), b'{"kind": ["deadlock"]}'), "must be a string")
    assert_refused(raw(session, fault_key("KI"), b'{"kind": "spawn", "count": 100000}'), f"[1, {MAX_SPAWN}]")
    assert_refused(raw(session, fault_key("KI"), b'{"kind": "spawn", "count": 1.5}'), "integer")
    assert_refused(raw(session, fault_key("KI"), b'{"kind": "exit", "code": 99999}'), "[0, 255]")
    assert_refused(raw(session, fault_key("KI"), b'{"kind": "spawn", "count": ' + b"9" * 5000 + b"}"), "digits")
    # the same thread still carries out a good request (one process: nothing changes)
    assert call(session, fault_key("KI"), {"kind": "spawn", "count": 1}, 3.0)["processes"] == 1
    assert pids(shared_stack, "KI") == before
    with pytest.raises(UsageError, match=r"\[1, 8\]"):
        inject("spawn", "KI", session=session, count=10_000)


def test_oversized_payloads_are_refused_on_every_side(
    shared_stack: Stack, session: zenoh.Session, stack_session: zenoh.Session
) -> None:
    big = b'{"component": "' + b"x" * (MAX_REQUEST_BYTES + 1) + b'"}'
    assert_refused(raw(session, "robot/launcher/status", big), "bytes")
    assert_refused(raw(stack_session, CALL_KEYS["Kick"], big), "over the limit")
    with pytest.raises(BadRequest, match="over the limit"):
        call(session, "robot/launcher/status", {"component": "x" * MAX_REQUEST_BYTES}, 3.0)


def test_client_timeouts_that_are_not_finite_and_bounded_are_refused(session: zenoh.Session) -> None:
    for bad in (math.nan, math.inf, 1e9, 0.0, -1.0):
        with pytest.raises(BadRequest):
            call(session, "robot/launcher/components", {}, bad)
        if bad != 0.0:
            with pytest.raises(UsageError):
                ZenohProcessControl(session, timeout=bad)
    with pytest.raises(RequestError) as error:
        call(session, "robot/nobody/here", {}, 0.3)
    assert error.value.answered is False


def test_a_flood_of_queued_status_requests_does_not_starve_a_supervisors_call(
    shared_stack: Stack, session: zenoh.Session
) -> None:
    answers = {"ok": 0, "busy": 0, "other": 0}
    others: list[object] = []
    lock = threading.Lock()
    done = threading.Event()

    def on_reply(reply: zenoh.Reply) -> None:
        with lock:
            body = json.loads(reply.ok.payload.to_bytes()) if reply.ok is not None else {"error": "error reply"}
            verdict = "busy" if "busy" in str(body.get("error", "")) else "ok" if "statuses" in body else "other"
            answers[verdict] += 1
            if verdict == "other":
                others.append(body)
            if sum(answers.values()) == 250:
                done.set()

    for _ in range(250):
        session.get("robot/launcher/status", handler=on_reply, payload=b"{}", timeout=60.0)
    remote = ZenohProcessControl(session, timeout=15.0)
    started = time.monotonic()
    assert remote.wait_ready("MO", 1.0) is True  # a call of the control lane: never behind the reads
    took = time.monotonic() - started
    assert took < 15.0  # the supervisor's call timeout
    before = pids(shared_stack, "SO")
    remote.stop("SO")
    remote.start("SO")
    assert remote.wait_ready("SO", 120.0) is True  # a loaded machine starts a service slowly
    assert pids(shared_stack, "SO") != before
    assert done.wait(60.0)
    # every request is answered (done): with the statuses, or at once with "busy" when the read
    # lane's queue was full; never with an error (Zenoh answers "Timeout" for a request the read
    # lane did not reach within the caller's timeout: a status must cost one pass over /proc)
    assert answers["ok"] > 0, answers
    assert answers["other"] == 0, (answers, others[:5])
    assert remote.status("MO").state == "running"


def test_a_handler_that_raises_anything_answers_an_error_and_the_worker_serves_the_next_request() -> None:
    endpoint = free_endpoint()
    server_session = open_session(listen=[endpoint])
    client = open_session(connect=[endpoint])
    try:
        calls = []

        def handler(request: dict[str, object]) -> dict[str, object]:
            calls.append(request)
            if request.get("boom") == "recursion":
                raise RecursionError("maximum recursion depth exceeded")
            if request.get("boom") == "attr":
                return {"n": request["n"].upper()}  # type: ignore[attr-defined]
            return {"echo": request}

        server = RequestServer(server_session, "probe", capacity=4)
        server.route("probe/echo", handler)
        time.sleep(0.3)
        with pytest.raises(RequestError, match="internal error in probe: RecursionError"):
            call(client, "probe/echo", {"boom": "recursion"}, 3.0)
        with pytest.raises(RequestError, match="internal error in probe: AttributeError"):
            call(client, "probe/echo", {"boom": "attr", "n": 1}, 3.0)
        with pytest.raises(RequestError, match="missing 'n'"):
            call(client, "probe/echo", {"boom": "attr"}, 3.0)
        assert call(client, "probe/echo", {"a": 1}, 3.0) == {"echo": {"a": 1}}
        assert (server.failed, server.answered) == (3, 1)
        server.close()
    finally:
        client.close()
        server_session.close()


@pytest.mark.parametrize("simulation", [False, True])
def test_a_services_fault_hook_exists_only_when_the_stack_runs_in_simulation(simulation: bool) -> None:
    endpoint = free_endpoint()
    hub = open_router(endpoint)
    env = {k: v for k, v in os.environ.items() if k != SIMULATION_ENV}
    if simulation:
        env[SIMULATION_ENV] = "1"
    service = subprocess.Popen(
        [sys.executable, "-m", "mbd.robot.services.so", "--endpoint", endpoint],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            if list(hub.liveliness().get(alive_key("SO"), timeout=1.0)):
                break
            time.sleep(0.2)
        else:
            pytest.fail("SO did not come up")
        answers = raw(hub, fault_key("SO"), b'{"kind": "spawn", "count": 1}', timeout=1.5)
        if simulation:
            assert answers and answers[0][0] == "ok"
        else:
            assert answers == []
            assert raw(hub, fault_key("SO"), b'{"kind": "exit"}', timeout=1.5) == []
            time.sleep(0.3)
            assert service.poll() is None
    finally:
        service.terminate()
        service.wait(timeout=10)
        hub.close()
