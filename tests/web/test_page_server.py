"""What every page shares (:class:`mbd.web.page.PageServer`): GET only, its own Host only, loopback
only, and an event stream that opens with a snapshot; the fleet page included."""

from __future__ import annotations

import http.client
from typing import Any

import pytest

from mbd.errors import UsageError
from mbd.fleet.server import FleetPage
from mbd.web.page import PageServer

pytestmark = pytest.mark.live  # serves on a loopback port


class Tiny(PageServer):
    title = "tiny page"
    assets = {"app.js": "text/javascript"}

    def snapshot(self) -> Any:
        return {"hello": 1}


class NoWatch:
    def subscribe(self, callback: Any) -> None:
        pass

    def robots(self) -> list[Any]:
        return []


def _ask(port: int, method: str, path: str, host: str) -> tuple[int, bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        connection.putrequest(method, path, skip_host=True)
        connection.putheader("Host", host)
        connection.endheaders()
        answer = connection.getresponse()
        if path == "/events":
            return answer.status, answer.read(27) if answer.status == 200 else answer.read()
        return answer.status, answer.read()
    finally:
        connection.close()


@pytest.mark.parametrize("page", ["tiny", "fleet"])
def test_a_page_answers_only_get_on_its_own_host(page: str) -> None:
    server: PageServer = Tiny("mbd.web") if page == "tiny" else FleetPage(NoWatch())  # type: ignore[arg-type]
    with server:
        own = f"127.0.0.1:{server.port}"
        assert _ask(server.port, "GET", "/", own)[0] == 200
        assert _ask(server.port, "GET", "/", f"localhost:{server.port}")[0] == 200
        assert _ask(server.port, "GET", "/", f"attacker.example:{server.port}")[0] == 421  # DNS rebinding
        assert _ask(server.port, "POST", "/", own)[0] == 405
        assert _ask(server.port, "GET", "/static/nothing.js", own)[0] == 404
        status, start = _ask(server.port, "GET", "/events", own)
        assert status == 200 and b"event: snapshot" in start


def test_a_page_is_never_served_beyond_loopback() -> None:
    with pytest.raises(UsageError, match="loopback only"):
        Tiny("mbd.web", host="0.0.0.0")
