"""The ``http``, ``tcp`` and ``command`` observers: real servers and commands on loopback,
fake-clock timing (grace, debounce, unknown, stale), and ``mbd validate`` on bad declarations."""

from __future__ import annotations

import http.server
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import psutil
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.cli.main import main
from mbd.observers.command import MAX_OUTPUT_BYTES, CommandObserver
from mbd.observers.http import HttpObserver
from mbd.observers.monitor import Monitor
from mbd.observers.probe import STALE_PERIODS, ProbeObserver
from mbd.observers.session import free_port
from mbd.observers.tcp import TcpObserver, parse_address
from tests.budget import examples

from .observer_helpers import declaration, robot_model


class _Handler(http.server.BaseHTTPRequestHandler):
    def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
        if self.path == "/slow":
            time.sleep(1.0)
        status, body = {"/health": (200, b"all ok"), "/bad": (502, b"bad gateway")}.get(self.path, (200, b"other"))
        self.send_response(status)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: Any) -> None:
        pass


@pytest.fixture
def web() -> Iterator[str]:
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


def probe_once(observer: ProbeObserver) -> tuple[bool, str]:
    return observer.probe()


def first_reading(observer: ProbeObserver, timeout: float = 10.0) -> bool | None:
    """Set the observer up (no session), wait for its first probe and evaluate."""
    observer.setup(None, time.monotonic)
    try:
        deadline = time.monotonic() + timeout
        while not observer.inbox and time.monotonic() < deadline:
            time.sleep(0.01)
        return observer.evaluate(time.monotonic())[observer.atoms[0]]
    finally:
        observer.shutdown()


def http_observer(url: str, **extra: str) -> HttpObserver:
    return HttpObserver(declaration("http", connection="MotionDelta", url=url, timeout_ms="300", grace_ms="0", **extra))


@pytest.mark.live
def test_http_is_true_for_the_status_and_body_and_false_for_anything_else(web: str) -> None:
    assert probe_once(http_observer(f"{web}/health")) == (True, "")
    assert probe_once(http_observer(f"{web}/health", body="ok")) == (True, "")
    assert probe_once(http_observer(f"{web}/health", body="nope")) == (
        False,
        f"{web}/health: the answer does not hold 'nope'",
    )
    assert probe_once(http_observer(f"{web}/bad")) == (False, f"{web}/bad: status 502, not 200")
    assert probe_once(http_observer(f"{web}/bad", status="502")) == (True, "")
    assert probe_once(http_observer(f"{web}/slow")) == (False, f"{web}/slow: no answer within 300 ms")
    closed = f"http://127.0.0.1:{free_port()}/health"
    assert probe_once(http_observer(closed)) == (False, f"{closed}: connection refused")
    assert first_reading(http_observer(f"{web}/health")) is True
    assert first_reading(http_observer(f"{web}/bad")) is False


@pytest.mark.live
def test_http_against_a_stopped_server_times_out_within_its_timeout() -> None:
    listener = socket.create_server(("127.0.0.1", 0))  # accepts (the kernel's backlog), never answers
    try:
        url = f"http://127.0.0.1:{listener.getsockname()[1]}/"
        began = time.monotonic()
        assert probe_once(http_observer(url)) == (False, f"{url}: no answer within 300 ms")
        assert time.monotonic() - began < 2.0
    finally:
        listener.close()


def tcp_observer(address: str, **extra: str) -> TcpObserver:
    return TcpObserver(
        declaration("tcp", connection="MotionDelta", address=address, timeout_ms="300", grace_ms="0", **extra)
    )


@pytest.mark.live
def test_tcp_connects_and_with_send_and_expect_needs_the_answer() -> None:
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]

    def answer() -> None:
        while True:
            try:
                link, _ = listener.accept()
            except OSError:
                return
            with link:
                if link.recv(64) == b"PING\r\n":
                    link.sendall(b"+PONG\r\n")

    threading.Thread(target=answer, daemon=True).start()
    try:
        assert probe_once(tcp_observer(f"127.0.0.1:{port}")) == (True, "")
        assert probe_once(tcp_observer(f"127.0.0.1:{port}", send="PING\\r\\n", expect="+PONG")) == (True, "")
        assert probe_once(tcp_observer(f"127.0.0.1:{port}", send="HELLO\\r\\n", expect="+PONG"))[0] is False
        assert first_reading(tcp_observer(f"127.0.0.1:{port}")) is True
    finally:
        listener.close()
    closed = f"127.0.0.1:{free_port()}"
    assert probe_once(tcp_observer(closed)) == (False, f"{closed}: connection refused")
    assert parse_address("[::1]:6379") == ("::1", 6379)


def command_observer(command: str, timeout_ms: str = "2000") -> CommandObserver:
    return CommandObserver(
        declaration("command", connection="MotionDelta", command=command, timeout_ms=timeout_ms, grace_ms="0")
    )


@pytest.mark.live
def test_command_exit_status_zero_is_true_and_its_output_is_bounded() -> None:
    assert probe_once(command_observer("true")) == (True, "")
    assert probe_once(command_observer("sh -c 'exit 3'")) == (False, "sh -c 'exit 3': exit status 3")
    loud = command_observer(f"python -c \"import sys; sys.stdout.write('x' * {4 * MAX_OUTPUT_BYTES})\"")
    assert probe_once(loud) == (True, "")
    assert len(loud.output) == MAX_OUTPUT_BYTES
    missing = command_observer("no-such-program-here")
    assert probe_once(missing) == (False, "no-such-program-here: No such file or directory")
    assert first_reading(command_observer("false")) is False


def _children_named(marker: str) -> list[psutil.Process]:
    return [p for p in psutil.process_iter(["cmdline"]) if marker in " ".join(p.info["cmdline"] or [])]


@pytest.mark.live
def test_a_command_over_its_timeout_is_killed_with_its_whole_group() -> None:
    marker = f"probe-marker-{os.getpid()}-{time.monotonic_ns()}"
    slow = command_observer(f"sh -c 'sleep 30 & sleep 31; : {marker}'", timeout_ms="300")
    began = time.monotonic()
    ok, reason = probe_once(slow)
    assert not ok and reason.endswith("no exit within 300 ms")
    assert time.monotonic() - began < 3.0
    deadline = time.monotonic() + 5
    while _children_named(marker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _children_named(marker) == []


@pytest.mark.live
def test_shutdown_joins_the_worker_and_kills_a_running_command() -> None:
    marker = f"probe-shutdown-{os.getpid()}-{time.monotonic_ns()}"
    observer = command_observer(f"sh -c 'sleep 30; : {marker}'", timeout_ms="20000")
    observer.setup(None, time.monotonic)
    worker = observer.worker
    assert worker is not None
    deadline = time.monotonic() + 5
    while not _children_named(marker) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert _children_named(marker)
    began = time.monotonic()
    observer.shutdown()
    assert time.monotonic() - began < 3.0
    assert not worker.thread.is_alive()
    assert _children_named(marker) == []
    assert not [t for t in threading.enumerate() if t.name.startswith("mbd-probe-")]


@pytest.mark.live
def test_probes_run_off_the_monitor_loop_a_slow_probe_does_not_slow_a_step(web: str) -> None:
    slow = HttpObserver(
        declaration("http", connection="MotionDelta", url=f"{web}/slow", timeout_ms="2000", period_ms="100")
    )
    with Monitor(robot_model(), observers=[slow]) as monitor:
        monitor.setup(None)
        began = time.monotonic()
        steps = 0
        while time.monotonic() - began < 0.5:
            monitor.step()
            steps += 1
            time.sleep(0.01)
        assert steps > 20  # a blocking probe would allow one or two


# -- timing on a fake clock ---------------------------------------------------------


def outcomes_observer(debounce: int = 1, grace_ms: str = "0", period_ms: str = "100") -> ProbeObserver:
    return TcpObserver(
        declaration(
            "tcp",
            connection="MotionDelta",
            address="127.0.0.1:1",
            timeout_ms="50",
            period_ms=period_ms,
            grace_ms=grace_ms,
            debounce=str(debounce),
        )
    )


def feed(observer: ProbeObserver, clock: list[float]) -> Callable[[float, bool | None], bool | None]:
    """Set the observer up on a fake clock without its worker; ``step(t, ok)`` delivers ``ok``
    (None: no outcome) at ``t`` and evaluates."""
    observer.setup(None, lambda: clock[0])
    observer.shutdown()  # the worker would probe for real: the test delivers outcomes itself

    def step(at: float, ok: bool | None) -> bool | None:
        clock[0] = at
        if ok is not None:
            observer.notify("probe", (ok, ""), at=at)
        return observer.evaluate(at)[observer.atoms[0]]

    return step


def test_unknown_before_the_first_probe_then_grace_then_false_and_stale_is_unknown() -> None:
    clock = [100.0]
    step = feed(outcomes_observer(grace_ms="500"), clock)
    assert step(100.1, None) is None
    assert step(100.2, False) is None  # within the grace: no verdict
    assert step(100.6, False) is False
    assert step(100.7, True) is True
    stale = STALE_PERIODS * (0.1 + 0.05)
    assert step(100.7 + stale - 0.01, None) is True
    assert step(100.7 + stale + 0.01, None) is None


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(min_value=1, max_value=4), st.lists(st.booleans(), min_size=1, max_size=40))
def test_debounce_reports_a_value_after_k_equal_probes_in_a_row(debounce: int, outcomes: list[bool]) -> None:
    clock = [0.0]
    step = feed(outcomes_observer(debounce=debounce), clock)
    reported: bool | None = None
    for index, ok in enumerate(outcomes):
        got = step(0.1 * (index + 1), ok)
        # brute force: the last `debounce` outcomes agree and differ from what is reported
        window = outcomes[max(0, index - debounce + 1) : index + 1]
        if len(window) == debounce and len(set(window)) == 1:
            reported = window[0]
        assert got is reported


# -- validation -------------------------------------------------------------------


def _validate(tmp_path: Path, observer: str, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    path = tmp_path / "m.xml"
    path.write_text(
        '<model name="m">\n'
        '  <component name="api" processes="1"><output connection="web"/></component>\n'
        '  <connection name="web"/>\n'
        f"  {observer}\n"
        "</model>\n"
    )
    status = main(["validate", str(path)])
    return status, capsys.readouterr().err.replace(str(path), "m.xml")


@pytest.mark.parametrize(
    ("observer", "said"),
    [
        (
            '<observer kind="http" connection="web" url="ftp://x/"/>',
            "url='ftp://x/' is not an http:// or https:// URL with a host",
        ),
        ('<observer kind="http" connection="web" url="http://127.0.0.1:99999/"/>', "has a port that is not a number"),
        ('<observer kind="http" connection="web" url="http://h/" status="700"/>', "status=700 is not an HTTP status"),
        ('<observer kind="http" connection="web" url="http://h/" timeout-ms="0"/>', "timeout-ms"),
        (
            '<observer kind="http" connection="nope" url="http://h/"/>',
            "connection='nope' names no connection of the model",
        ),
        ('<observer kind="http" url="http://h/"/>', "needs exactly one of connection or component"),
        ('<observer kind="tcp" connection="web" address="localhost"/>', "address='localhost' is not HOST:PORT"),
        ('<observer kind="tcp" connection="web" address="h:1" send="PING"/>', "send=... needs expect=..."),
        ('<observer kind="command" connection="web" command=""/>', "command"),
        ('<observer kind="command" connection="web" command="true" timeout-ms="90000"/>', "over the limit of 60000"),
        ('<observer kind="command" connection="web" command="true" cwd="no/such"/>', "is not a folder"),
    ],
)
def test_a_bad_probe_declaration_is_one_line_naming_file_and_line(
    tmp_path: Path, observer: str, said: str, capsys: pytest.CaptureFixture[str]
) -> None:
    status, err = _validate(tmp_path, observer, capsys)
    assert status == 2
    assert len(err.splitlines()) == 1 and err.startswith("m.xml:4: ") and said in err, err


def test_good_probe_declarations_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for observer in (
        '<observer kind="http" connection="web" url="http://127.0.0.1:8080/health" period-ms="500" timeout-ms="300" status="200" body="ok"/>',
        '<observer kind="tcp" component="api" address="127.0.0.1:6379" send="PING\\r\\n" expect="+PONG"/>',
        '<observer kind="command" connection="web" command="python -c pass" debounce="2" grace-ms="0"/>',
    ):
        status, err = _validate(tmp_path, observer, capsys)
        assert status == 0, err


@pytest.mark.live
def test_the_monitor_runs_probe_observers_without_any_session(web: str) -> None:
    observers = [http_observer(f"{web}/health"), tcp_observer(web.removeprefix("http://"))]
    with Monitor(robot_model(), observers=observers, tick=0.01) as monitor:
        monitor.setup(None)
        assert monitor.arrival_deadline() is None and monitor.silence() is None
        deadline = time.monotonic() + 10
        while monitor.values.get("correct(MotionDelta)") is not True and time.monotonic() < deadline:
            monitor.step()
            time.sleep(0.01)
        assert monitor.known() == {"correct(MotionDelta)": True}
