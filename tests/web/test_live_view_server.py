"""The live view's server on a real loopback socket: the page, the graph, the state and the event stream."""

from __future__ import annotations

import http.client
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

import mbd
from mbd.errors import UsageError
from mbd.events import Detection, Diagnosis, EventLog, Observation, Started
from mbd.web.server import LiveView, parse_http_address

MODELS = Path(__file__).resolve().parents[2] / "sam_models"


@pytest.fixture
def view() -> Iterator[LiveView]:
    log = EventLog()
    log.append(Started(time.time(), model="robot"))
    log.append(Observation(time.time(), atom="correct(CAN_1)", value=True))
    live = LiveView(mbd.load_model(str(MODELS / "robot.xml")), log, port=0)
    with live:
        yield live


def get(view: LiveView, path: str, method: str = "GET") -> tuple[int, dict[str, str], bytes]:
    connection = http.client.HTTPConnection(view.host, view.port, timeout=10)
    try:
        connection.request(method, path)
        response = connection.getresponse()
        return response.status, dict(response.getheaders()), response.read()
    finally:
        connection.close()


class Stream:
    """A reader of one text/event-stream response."""

    def __init__(self, view: LiveView) -> None:
        self.connection = http.client.HTTPConnection(view.host, view.port, timeout=10)
        self.connection.request("GET", "/events")
        self.response = self.connection.getresponse()
        assert self.response.status == 200
        assert self.response.getheader("Content-Type", "").startswith("text/event-stream")

    def next(self) -> tuple[str, Any]:
        kind, data = "", ""
        while True:
            line = self.response.readline().decode()
            if line in ("\n", ""):
                if data:
                    return kind, json.loads(data)
                if line == "":
                    raise EOFError("stream closed")
                continue
            if line.startswith("event: "):
                kind = line[7:].strip()
            elif line.startswith("data: "):
                data += line[6:].strip()

    def close(self) -> None:
        self.connection.close()


@pytest.mark.live
def test_the_page_its_assets_and_the_graph_are_served_without_anything_external(view: LiveView) -> None:
    status, headers, body = get(view, "/")
    assert status == 200 and headers["Content-Type"].startswith("text/html")
    assert b"/static/app.js" in body and b"http" not in body.replace(b"http-equiv", b"")
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    for asset in ("app.js", "timeline.js", "style.css", "timeline.css"):
        assert get(view, f"/static/{asset}")[0] == 200
    assert get(view, "/static/../server.py")[0] == 404
    status, headers, body = get(view, "/graph.svg")
    assert status == 200 and headers["Content-Type"] == "image/svg+xml" and body.count(b'class="node"') == 10


@pytest.mark.live
def test_the_page_only_reads(view: LiveView) -> None:
    for method in ("POST", "PUT", "DELETE"):
        assert get(view, "/api/state", method)[0] == 405


@pytest.mark.live
def test_the_stream_starts_with_the_state_then_brings_each_event_at_once(view: LiveView) -> None:
    stream = Stream(view)
    try:
        kind, snapshot = stream.next()
        assert kind == "snapshot" and snapshot["model"] == "robot"
        assert [e["kind"] for e in snapshot["events"]] == ["started", "observation"]
        assert snapshot["observations"]["correct(CAN_1)"]["value"] is True
        sent = time.time()
        view.log.append(Observation(sent, atom="correct(MotionDelta)", value=False))
        view.log.append(Detection(sent, observations={"correct(MotionDelta)": False}))
        kind, update = stream.next()
        assert kind == "update" and update["event"]["atom"] == "correct(MotionDelta)"
        kind, update = stream.next()
        assert update["event"]["kind"] == "detection" and update["components"]["MO"]["state"] == "suspected"
        assert time.time() - sent < 2.0
        view.log.append(
            Diagnosis(
                time.time(),
                diagnoses=(("MO",),),
                conflicts=(("MO",),),
                observations={"correct(MotionDelta)": False, "correct(CAN_1)": True},
            )
        )
        kind, update = stream.next()
        assert update["components"] == {"MO": {"state": "diagnosed", "since": update["event"]["at"]}}
        assert "so MO is faulty" in update["event"]["explanation"][0]["summary"]
    finally:
        stream.close()
    status, _, body = get(view, "/api/state")
    assert status == 200 and json.loads(body)["components"]["MO"]["state"] == "diagnosed"


@pytest.mark.live
def test_closing_the_view_ends_every_stream(view: LiveView) -> None:
    stream = Stream(view)
    assert stream.next()[0] == "snapshot"
    view.close()
    with pytest.raises((EOFError, OSError, http.client.HTTPException)):
        stream.next()
    stream.close()


@pytest.mark.parametrize(
    "text, expected",
    [
        ("127.0.0.1:8080", ("127.0.0.1", 8080)),
        (":0", ("127.0.0.1", 0)),
        ("8081", ("127.0.0.1", 8081)),
        ("localhost:9000", ("localhost", 9000)),
        ("[::1]:8080", ("::1", 8080)),
        ("127.0.0.2:80", ("127.0.0.2", 80)),
    ],
)
def test_loopback_addresses_are_accepted(text: str, expected: tuple[str, int]) -> None:
    assert parse_http_address(text) == expected


@pytest.mark.parametrize(
    "text", ["0.0.0.0:8080", "192.168.1.5:8080", "[::]:8080", "example.org:80", "127.0.0.1:99999", "127.0.0.1:http"]
)
def test_other_addresses_are_refused(text: str) -> None:
    with pytest.raises(UsageError):
        parse_http_address(text)


@pytest.mark.live
def test_mbd_supervise_refuses_a_non_loopback_address_with_one_line() -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(MODELS / "msl.xml"),
            "--http",
            "0.0.0.0:8080",
            "--connect",
            "tcp/127.0.0.1:1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "loopback" in done.stderr


@pytest.mark.live
def test_the_state_of_a_past_moment_is_rebuilt_from_the_log(view: LiveView) -> None:
    at = time.time()
    view.log.append(Observation(at, atom="correct(MotionDelta)", value=False))
    view.log.append(Detection(at, observations={"correct(MotionDelta)": False}))
    view.log.append(Diagnosis(at + 0.5, diagnoses=(("MO",),), conflicts=(("MO",),)))
    wait = time.monotonic() + 5
    while view.state.seq < 5 and time.monotonic() < wait:
        time.sleep(0.02)
    states = {}
    for moment in (at - 1, at + 0.1, at + 1):
        status, _, body = get(view, f"/api/state?at={moment}")
        assert status == 200
        states[moment] = json.loads(body)["components"]["MO"]["state"]
    assert list(states.values()) == ["running", "suspected", "diagnosed"]
    assert get(view, "/api/state?at=soon")[0] == 400


def ask_with_host(view: LiveView, host: str | None) -> int:
    connection = http.client.HTTPConnection(view.host, view.port, timeout=10)
    try:
        if host is None:  # no Host header at all
            connection.putrequest("GET", "/api/state", skip_host=True)
        else:
            connection.putrequest("GET", "/api/state", skip_host=True)
            connection.putheader("Host", host)
        connection.endheaders()
        return connection.getresponse().status
    finally:
        connection.close()


@pytest.mark.live
def test_a_request_for_another_host_name_is_refused_as_a_dns_rebinding_page_would_send(view: LiveView) -> None:
    assert ask_with_host(view, f"{view.host}:{view.port}") == 200
    assert ask_with_host(view, f"localhost:{view.port}") == 200
    assert ask_with_host(view, f"LOCALHOST:{view.port}") == 200
    for host in (
        f"attacker.example:{view.port}",
        "attacker.example",
        f"localhost:{view.port + 1}",
        f"{view.host}",
        f"{view.host}.nip.io:{view.port}",
    ):
        assert ask_with_host(view, host) == 421, host
    for absent in ("", None):  # none, or empty: refused too (aiohttp itself answers 400 to a missing one)
        assert ask_with_host(view, absent) in (400, 421), absent
