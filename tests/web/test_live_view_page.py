"""The page in a real browser against the view fed in-process (no daemon): bounded, filterable."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Iterator

import pytest

import mbd
from mbd.events import Detection, EventLog, Observation, Repair, RepairStarted, Started
from mbd.web.server import LiveView

from .web_browser import chromium, needs_browser, wait_for

pytestmark = [pytest.mark.live, needs_browser]
MODELS = Path(__file__).resolve().parents[2] / "sam_models"


@pytest.fixture
def browser() -> Iterator[Any]:
    driver = chromium(1200, 900)
    try:
        yield driver
    finally:
        driver.quit()


def test_the_page_holds_a_bounded_number_of_events_and_filters_by_component(browser: Any, tmp_path: Path) -> None:
    log = EventLog()
    log.append(Started(time.time(), model="robot"))
    view = LiveView(mbd.load_model(str(MODELS / "robot.xml")), log, port=0, event_limit=40)
    with view:
        browser.get(view.url)
        wait_for(
            lambda: browser.execute_script("return document.getElementById('status').textContent") == "live",
            30,
            "the page to go live",
        )
        for n in range(150):  # far more than the page may hold
            log.append(Observation(time.time(), atom="correct(MotionDelta)", value=n % 2 == 1))
        log.append(Detection(time.time(), observations={"correct(MotionDelta)": False}))
        log.append(RepairStarted(time.time(), attempt="a", stop_order=("BE", "MO"), start_order=("MO", "BE")))
        log.append(Repair(time.time(), attempt="a", outcome="repaired", stopped=("BE", "MO"), started=("MO", "BE")))
        log.append(RepairStarted(time.time(), attempt="b", stop_order=("LASER",), start_order=("LASER",)))
        # a page that falls behind by more than the limit is sent a fresh snapshot instead
        wait_for(lambda: browser.execute_script("return window.mbdSeq") == view.state.seq, 30, "every event")
        assert browser.execute_script("return window.mbdEventsSeen.length") <= 40
        held = browser.execute_script("return document.getElementById('event-count').textContent")
        assert "of 40 held (at most 40)" in held
        kinds = browser.execute_script(
            "return Array.from(document.querySelectorAll('#events li')).map(li => li.dataset.kind)"
        )
        assert kinds[:3] == ["repair-started", "repair", "repair-started"]  # newest first, observations hidden
        assert "observation" not in kinds
        browser.find_element("css selector", "#filter option[value='LASER']").click()
        wait_for(
            lambda: (
                browser.execute_script(
                    "return Array.from(document.querySelectorAll('#events li')).map(li => li.dataset.kind).join()"
                )
                == "repair-started"
            ),
            10,
            "only LASER's events",
        )
        rows = browser.execute_script("return document.querySelectorAll('#observations tbody tr').length")
        assert rows == 1
        browser.save_screenshot(str(tmp_path / "bounded.png"))
