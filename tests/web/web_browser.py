"""Helpers for the browser tests: Debian's headless Chromium through Selenium, a live daemon."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

import pytest

CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and os.path.exists(p)), None)
CHROMEDRIVER = next(
    (p for p in (shutil.which("chromedriver"), "/usr/bin/chromedriver") if p and os.path.exists(p)), None
)

needs_browser = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="needs Debian's chromium and chromium-driver (.ci/run installs them)",
)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def chromium(width: int = 1400, height: int = 1300) -> Any:
    """A headless Chromium driven by Selenium (no browser or driver download: Debian's own)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = str(CHROMIUM)
    for argument in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        f"--window-size={width},{height}",
        "--no-first-run",
        "--disable-extensions",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ):
        options.add_argument(argument)
    return webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)


def wait_for(condition: Callable[[], Any], timeout: float, what: str, step: float = 0.1) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


class Daemon:
    """``mbd supervise MODEL --http ...`` as a child process; its stderr kept for the report."""

    def __init__(self, model: str | Path, endpoint: str, folder: Path, port: int, *extra: str) -> None:
        self.events = folder / "events.jsonl"
        self.port = port
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}  # the same state folder as the stack: its credentials
        command = [
            sys.executable,
            "-m",
            "mbd",
            "supervise",
            str(model),
            "--observers",
            "robot-stack",
            "--connect",
            endpoint,
            "--events",
            str(self.events),
            "--history",
            str(folder / "history.json"),
            "--http",
            f"127.0.0.1:{port}",
            *extra,
        ]
        self.stdout = open(folder / "supervise.out", "w")
        self.process = subprocess.Popen(
            command, stdout=self.stdout, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True
        )
        self.stderr: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self.stderr.append(line)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    def wait_serving(self, timeout: float = 60.0) -> None:
        def up() -> bool:
            if self.process.poll() is not None:
                raise AssertionError(f"mbd supervise ended ({self.process.returncode}): {''.join(self.stderr)[-2000:]}")
            return any("live view on" in line for line in self.stderr)

        wait_for(up, timeout, "the live view to listen")

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, 9)
                self.process.wait(5)
        self.stdout.close()
