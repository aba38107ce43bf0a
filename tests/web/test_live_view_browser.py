"""The live view in a real browser (Debian's headless Chromium through Selenium) against a live
``mbd supervise`` on the robot stack: the page loads, draws one node per component, and follows a
deadlocked MO through suspected, diagnosed, restarting and running, each within 2 s of the
supervisor's own event; the event list shows the diagnosis and the repair.  A screenshot of each
state is kept under the test's temporary folder (``screens/``).
"""

from __future__ import annotations

import base64
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

from .web_browser import Daemon, chromium, free_port, needs_browser, wait_for

pytestmark = [pytest.mark.live, needs_browser]

LATENCY = 2.0  # seconds between the supervisor's event and the page showing it


@pytest.fixture
def live(tmp_path: Path) -> Iterator[tuple[Stack, Daemon]]:
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    stack.start(timeout=120)  # a loaded machine starts the eleven services slowly
    daemon = None
    try:
        daemon = Daemon(DEFAULT_MODEL, stack.endpoint, tmp_path, free_port())
        daemon.wait_serving()
        yield stack, daemon
    finally:
        if daemon is not None:
            daemon.stop()
        stack.stop()


@pytest.fixture
def browser() -> Iterator[Any]:
    driver = chromium()
    try:
        yield driver
    finally:
        driver.quit()


CHANGED = """
var last = arguments[0], done = arguments[arguments.length - 1];
var node = document.querySelector('#graph .node[data-component="MO"]');
if (node.dataset.state !== last) { done(node.dataset.state); return; }
var observer = new MutationObserver(function () { observer.disconnect(); done(node.dataset.state); });
observer.observe(node, {attributes: true, attributeFilter: ["data-state"]});
setTimeout(function () { observer.disconnect(); done(node.dataset.state); }, 1000);
"""


def snap(browser: Any, path: Path) -> None:
    """A screenshot through the DevTools protocol (JPEG: several times faster than PNG)."""
    shot = browser.execute_cdp_cmd("Page.captureScreenshot", {"format": "jpeg", "quality": 70})
    path.write_bytes(base64.b64decode(shot["data"]))


def read_events(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_a_deadlocked_mo_is_followed_live_on_the_page(live: tuple[Stack, Daemon], browser: Any, tmp_path: Path) -> None:
    stack, daemon = live
    screens = tmp_path / "screens"
    screens.mkdir()
    browser.get(daemon.url)
    nodes = wait_for(
        lambda: browser.execute_script(
            "return Array.from(document.querySelectorAll('#graph .node')).map(n => n.dataset.component)"
        ),
        30,
        "the component graph",
    )
    import mbd

    model = mbd.load_model(str(DEFAULT_MODEL))
    assert sorted(nodes) == sorted(model.components)  # one node per component
    # the stack healthy as the page shows it: MotionDelta observed correct, MO running
    wait_for(
        lambda: browser.execute_script(
            "var r = document.querySelector('#observations tr[data-atom=\"correct(MotionDelta)\"] td.value');"
            "return r && r.textContent === 'true' &&"
            " document.querySelector('#graph .node[data-component=\"MO\"]').dataset.state === 'running';"
        ),
        60,
        "the page to show MO running with correct(MotionDelta) true",
    )
    assert browser.execute_script("return document.getElementById('status').textContent") == "live"
    browser.save_screenshot(str(screens / "0-healthy.png"))

    injected = time.time()
    done = subprocess.run(
        [sys.executable, "-m", "mbd", "inject", "deadlock", "MO", "--endpoint", stack.endpoint],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr

    shots: list[str] = []
    timings: list[dict[str, Any]] = []
    last = "running"
    end = time.monotonic() + 120
    read_log = "return window.mbdStateLog.filter(e => e.component === 'MO')"
    browser.set_script_timeout(10)
    while time.monotonic() < end:
        # wait in the page for MO's node to change (a MutationObserver), then photograph at once
        state = browser.execute_async_script(CHANGED, last)
        if state != last:
            begun = time.time()
            snap(browser, screens / f"{len(shots) + 1}-{state}.jpg")
            shots.append(f"{len(shots) + 1}-{state}.jpg")
            timings.append({"state": state, "seen": begun, "shot": time.time()})
            last = state
        states = [e["state"] for e in browser.execute_script(read_log)]
        if "restarting" in states and states[-1] == "running" and state == "running":
            break
    mo_log = browser.execute_script(read_log)
    (screens / "states.json").write_text(json.dumps({"page": mo_log, "screenshots": timings}, indent=1))
    states = [e["state"] for e in mo_log]
    assert "restarting" in states, states
    # suspected, diagnosed, restarting, running in this order
    order = [s for s in states if s in ("suspected", "diagnosed", "restarting", "running")]
    first = {s: order.index(s) for s in ("suspected", "diagnosed", "restarting")}
    assert first["suspected"] < first["diagnosed"] < first["restarting"] < len(order) - 1 and order[-1] == "running", (
        order
    )

    events = [e for e in read_events(daemon.events) if e["at"] >= injected - 1]
    shown = {
        s: next(e["at"] for e in mo_log if e["state"] == s and e["at"] >= injected - 1)
        for s in ("suspected", "diagnosed", "restarting")
    }
    detection = next(
        e
        for e in events
        if e["kind"] == "detection"
        and any(a in e["observations"] for a in ("correct(MotionDelta)", "correct(MotorSpeeds)"))
    )
    diagnosis = next(e for e in events if e["kind"] == "diagnosis" and ["MO"] in e["diagnoses"])
    started = next(e for e in events if e["kind"] == "repair-started" and "MO" in e["stop_order"])
    ended = next(
        e
        for e in events
        if e["at"] >= started["at"]
        and ((e["kind"] == "repair" and e["outcome"] in ("repaired", "completed")) or e["kind"] == "recovered")
    )
    running_again = next(e["at"] for e in mo_log if e["state"] == "running" and e["at"] >= shown["restarting"])
    for what, supervisor_at, page_at in (
        ("suspected", detection["at"], shown["suspected"]),
        ("diagnosed", diagnosis["at"], shown["diagnosed"]),
        ("restarting", started["at"], shown["restarting"]),
        ("running", ended["at"], running_again),
    ):
        assert -0.5 <= page_at - supervisor_at <= LATENCY, (what, page_at - supervisor_at)

    # the event list shows the diagnosis and the repair, each within 2 s of the supervisor's event
    seen = browser.execute_script("return window.mbdEventsSeen")
    for event in (diagnosis, next(e for e in events if e["kind"] == "repair" and e["at"] >= started["at"])):
        arrival = next(s["seen"] for s in seen if s["kind"] == event["kind"] and abs(s["at"] - event["at"]) < 1e-3)
        assert arrival - event["at"] <= LATENCY, (event["kind"], arrival - event["at"])
    listed = browser.execute_script(
        "return Array.from(document.querySelectorAll('#events li')).map(li => li.dataset.kind + ' ' + li.textContent)"
    )
    assert any(item.startswith("diagnosis") and "{MO}" in item for item in listed), listed[:10]
    assert any(item.startswith("repair ") for item in listed), listed[:10]
    explanation = browser.execute_script(
        "var li = document.querySelector('#events li[data-kind=\"diagnosis\"] .why li'); return li && li.textContent"
    )
    assert explanation and "MO" in explanation
    snap(browser, screens / f"{len(shots) + 1}-after.jpg")
    # each state as the page showed it at the supervisor's own moment (/?at=T, rebuilt from its
    # log): a diagnosis followed within milliseconds by its restart is photographed this way too
    for number, (state, event) in enumerate(
        (("suspected", detection), ("diagnosed", diagnosis), ("restarting", started), ("running", ended)), 1
    ):
        browser.get(f"{daemon.url}?at={event['at']!r}")
        wait_for(
            lambda: browser.execute_script(
                "var n = document.querySelector('#graph .node[data-component=\"MO\"]');"
                "return document.getElementById('status').textContent.indexOf('as of') === 0 && n && n.dataset.state === arguments[0];",
                state,
            ),
            20,
            f"the page as of the {event['kind']} to show MO {state}",
        )
        browser.save_screenshot(str(screens / f"as-of-{number}-{state}.png"))
    # the picture of the documentation: midway through the repair
    browser.get(f"{daemon.url}?at={(started['at'] + ended['at']) / 2!r}")
    wait_for(
        lambda: browser.execute_script(
            "return document.querySelector('#graph .node[data-component=\"MO\"]').dataset.state === 'restarting'"
        ),
        20,
        "the page midway through the repair",
    )
    time.sleep(0.5)
    browser.save_screenshot(str(screens / "during-repair.png"))
    kept = sorted(p.name for p in screens.iterdir())
    assert all(
        f"as-of-{n}-{s}.png" in kept for n, s in enumerate(("suspected", "diagnosed", "restarting", "running"), 1)
    )
