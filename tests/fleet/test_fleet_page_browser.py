"""The fleet page in a real browser (Debian's headless Chromium through Selenium), fed by a real
:class:`~mbd.fleet.watch.FleetWatch` over Zenoh on loopback: robots appear, change and go away live."""

from __future__ import annotations

import json
import time
from typing import Any, Iterator

import pytest
import zenoh

from mbd.fleet.server import FleetPage
from mbd.fleet.watch import FleetWatch
from tests.web.web_browser import chromium, free_port, needs_browser, wait_for

pytestmark = [pytest.mark.live, needs_browser]


def _config(mode: str, endpoint: str, namespace: str = "") -> zenoh.Config:
    config: zenoh.Config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints" if mode == "router" else "connect/endpoints", json.dumps([endpoint]))
    if namespace:
        config.insert_json5("namespace", json.dumps(namespace))
    return config


class FakeSupervisor:
    """What a robot's supervisor publishes for the fleet: its token and its status samples."""

    def __init__(self, endpoint: str, robot: str, config: zenoh.Config | None = None) -> None:
        if config is not None:
            config.insert_json5("mode", '"client"')
        self.session = zenoh.open(config or _config("client", endpoint, robot))
        self.token = self.session.liveliness().declare_token("robot/supervisor/alive")
        self.status = self.session.declare_publisher("robot/supervisor/status")
        self.events = self.session.declare_publisher("robot/supervisor/events")

    def say(self, healthy: bool, phase: str = "monitoring", live_view: str = "") -> None:
        self.status.put(
            json.dumps(
                {
                    "at": time.time(),
                    "healthy": healthy,
                    "phase": phase,
                    "reason": "" if healthy else "false: correct(WorldState)",
                    "live_view": live_view,
                }
            )
        )

    def close(self) -> None:
        self.session.close()


@pytest.fixture
def fleet() -> Iterator[tuple[str, FleetPage]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = zenoh.open(_config("router", endpoint))
    session = zenoh.open(_config("client", endpoint))
    watch = FleetWatch(session, stale=60.0)
    page = FleetPage(watch, port=0)
    page.start()
    watch.start()
    try:
        yield endpoint, page
    finally:
        watch.close()
        page.close()
        session.close()
        router.close()


@pytest.fixture
def browser() -> Iterator[Any]:
    driver = chromium()
    try:
        yield driver
    finally:
        driver.quit()


ROWS = "return Array.from(document.querySelectorAll('#fleet tbody tr')).map(r => [r.dataset.robot, r.dataset.health])"


@pytest.mark.timeout(180)
def test_robots_appear_change_and_disappear_live_on_the_fleet_page(fleet: tuple[str, FleetPage], browser: Any) -> None:
    endpoint, page = fleet
    one = FakeSupervisor(endpoint, "r1")
    two = FakeSupervisor(endpoint, "r2")
    try:
        browser.get(page.url)
        wait_for(
            lambda: browser.execute_script("return document.getElementById('status').textContent") == "live",
            30,
            "the page's event stream",
        )
        one.say(True, live_view="http://127.0.0.1:8080/")
        two.say(False, phase="repairing")
        wait_for(
            lambda: browser.execute_script(ROWS) == [["r1", "healthy"], ["r2", "unhealthy"]],
            30,
            "two robots on the page",
        )
        link = browser.execute_script("return document.querySelector('tr[data-robot=r1] td.live-view a').href")
        assert link == "http://127.0.0.1:8080/"
        assert (
            browser.execute_script("return document.querySelector('tr[data-robot=r2] td.phase').textContent")
            == "repairing"
        )
        assert browser.execute_script("return document.querySelector('tr[data-robot=r2] td.live-view a')") is None
        two.say(True)
        wait_for(lambda: browser.execute_script(ROWS) == [["r1", "healthy"], ["r2", "healthy"]], 30, "r2 healthy")
        two.close()  # its supervisor's session ends: its token goes
        wait_for(lambda: browser.execute_script(ROWS) == [["r1", "healthy"], ["r2", "unknown"]], 30, "r2 unknown")
        browser.refresh()  # a page opened later gets the same state from the snapshot
        wait_for(lambda: browser.execute_script(ROWS) == [["r1", "healthy"], ["r2", "unknown"]], 30, "the snapshot")
        assert browser.execute_script("return document.getElementById('count').textContent") == "2"
    finally:
        one.close()
