"""The live view's cost: the supervisor's CPU with one page open, on the idle robot stack.

One robot stack (every service its own process), one ``mbd supervise MODEL --http`` daemon;
the daemon's CPU (user + system, all its threads: observers, Zenoh, the view) is measured over
``SECONDS`` with no page open (the baseline) and then with one page open in Debian's headless
Chromium (ours).  The figures are CPU percent of one core, in ``extra_info`` and printed.

Run: ``pytest bench/test_live_view_bench.py --benchmark-only -s``.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from typing import Any, Iterator

import psutil
import pytest

from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

SECONDS = 30.0
GROUP = "live view: supervisor CPU, idle stack"
CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
_FIGURES: dict[str, float] = {}

pytestmark = pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None, reason="needs Debian's chromium")


def _port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: Any) -> Iterator[tuple[psutil.Process, str]]:
    folder = tmp_path_factory.mktemp("live-view")
    stack = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=folder / "logs")
    stack.start(timeout=120)
    port = _port()
    env = dict(os.environ)  # the same state folder as the stack: its credentials
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(DEFAULT_MODEL),
            "--observers",
            "robot-stack",
            "--connect",
            stack.endpoint,
            "--events",
            str(folder / "events.jsonl"),
            "--http",
            f"127.0.0.1:{port}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    try:
        url = f"http://127.0.0.1:{port}/"
        end = time.monotonic() + 60
        while time.monotonic() < end:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                time.sleep(0.2)
        time.sleep(10)  # the observers' start-up grace: measure the idle stack, not its start
        yield psutil.Process(process.pid), url
    finally:
        process.terminate()
        try:
            process.wait(20)
        except subprocess.TimeoutExpired:
            process.kill()
        stack.stop()


def _cpu_percent(process: psutil.Process, seconds: float) -> float:
    before = process.cpu_times()
    time.sleep(seconds)
    after = process.cpu_times()
    used = (after.user - before.user) + (after.system - before.system)
    return 100.0 * used / seconds


@pytest.mark.benchmark(group=GROUP)
def test_bench_supervisor_cpu_without_a_page(benchmark: Any, daemon: tuple[psutil.Process, str]) -> None:
    process, _ = daemon
    figures: list[float] = []
    benchmark.pedantic(lambda: figures.append(_cpu_percent(process, SECONDS)), rounds=1, iterations=1)
    _FIGURES["baseline"] = figures[0]
    benchmark.extra_info["cpu_percent_of_one_core"] = round(figures[0], 2)
    print(f"\nsupervisor, no page open: {figures[0]:.2f} % of one core over {SECONDS:g} s")


@pytest.mark.benchmark(group=GROUP)
def test_bench_supervisor_cpu_with_one_page_open(benchmark: Any, daemon: tuple[psutil.Process, str]) -> None:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    process, url = daemon
    options = Options()
    options.binary_location = str(CHROMIUM)
    for argument in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--window-size=1400,1300",
    ):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    try:
        driver.get(url)
        end = time.monotonic() + 30
        while (
            time.monotonic() < end
            and driver.execute_script("return document.getElementById('status').textContent") != "live"
        ):
            time.sleep(0.2)
        time.sleep(2)
        figures: list[float] = []
        benchmark.pedantic(lambda: figures.append(_cpu_percent(process, SECONDS)), rounds=1, iterations=1)
        assert driver.execute_script("return document.getElementById('status').textContent") == "live"
    finally:
        driver.quit()
    _FIGURES["ours"] = figures[0]
    benchmark.extra_info["cpu_percent_of_one_core"] = round(figures[0], 2)
    baseline = _FIGURES.get("baseline")
    if baseline is not None:
        benchmark.extra_info["page_increment_percent"] = round(figures[0] - baseline, 2)
    print(
        f"\nsupervisor, one page open: {figures[0]:.2f} % of one core over {SECONDS:g} s"
        + (f" (no page: {baseline:.2f} %, the page adds {figures[0] - baseline:+.2f})" if baseline is not None else "")
    )
