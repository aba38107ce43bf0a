"""``mbd fleet`` and the fleet options of ``mbd robot``, ``mbd supervise`` and ``mbd inject``:
one JSON line per change, and one clear line with exit status 2 for bad options."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mbd.observers.session import make_config
from mbd.robot.launcher.router import RouterProcess
from tests.web.web_browser import free_port

from .test_fleet_page_browser import FakeSupervisor

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def _mbd(*args: str, env: dict[str, str] | None = None, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


pytestmark = pytest.mark.live


@pytest.fixture
def state(tmp_path: Path) -> dict[str, str]:
    return {**{k: v for k, v in os.environ.items() if not k.startswith("MBD_")}, "XDG_STATE_HOME": str(tmp_path)}


@pytest.mark.parametrize(
    "argv, says",
    [
        (["fleet", "--connect", "tcp/10.1.2.3:7447"], "--connect"),
        (["fleet", "--connect", "tcp/127.0.0.1:7447", "--http", "0.0.0.0:8080"], "loopback"),
        (["fleet", "--connect", "tcp/127.0.0.1:7447", "--duration", "-1"], "positive"),
        (["robot", "--namespace", "a/b", "--duration", "1"], "namespace"),
        (["robot", "--namespace", "r1", "--link", "tcp/127.0.0.1:7447", "--duration", "1"], "--link needs TLS"),
        (["router", "--listen", "tcp/127.0.0.1:7447", "--link", "tcp/127.0.0.1:7448"], "--link needs TLS"),
        (["supervise", "sam_models/fleet_robot.xml", "--namespace", "**"], "namespace"),
        (["inject", "deadlock", "WM", "--namespace", "r 1"], "namespace"),
    ],
)
def test_bad_fleet_options_get_one_line_and_status_2(argv: list[str], says: str, state: dict[str, str]) -> None:
    done = _mbd(*argv, env=state)
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and "Traceback" not in done.stderr


def test_no_router_on_the_endpoint_is_status_4(state: dict[str, str]) -> None:
    done = _mbd("fleet", "--connect", f"tcp/127.0.0.1:{free_port()}", "--duration", "1", env=state)
    assert done.returncode == 4, done.stderr
    assert "no router answers" in done.stderr


@pytest.mark.timeout(180)
def test_the_fleet_prints_one_json_line_per_change_of_a_robot(
    state: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    for name, value in state.items():
        monkeypatch.setenv(name, value)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = RouterProcess([endpoint], state, base_station=True)  # a base station's, with its access rules
    router.start(timeout=60)
    robot = FakeSupervisor(endpoint, "r7", make_config(connect=[endpoint], role="supervisor", namespace="r7"))
    fleet = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mbd",
            "fleet",
            "--connect",
            endpoint,
            "--duration",
            "25",
            "--format",
            "json",
            "--stale",
            "2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=state,
        start_new_session=True,
    )
    try:
        time.sleep(8.0)  # the fleet view is up (a loaded machine starts Python slowly)
        for healthy in (True, True, False, True):
            robot.say(healthy)
            time.sleep(0.5)
        time.sleep(3.0)  # silent longer than --stale: unknown
        out, err = fleet.communicate(timeout=60)
    finally:
        if fleet.poll() is None:
            fleet.kill()
        robot.close()
        router.stop()
    assert fleet.returncode == 0, err
    records = [json.loads(line) for line in out.splitlines()]
    assert {r["robot"] for r in records} == {"r7"}
    assert [r["health"] for r in records][-4:] == ["healthy", "unhealthy", "healthy", "unknown"]
    assert all(isinstance(r["at"], float) and r["phase"] in ("", "monitoring") for r in records)
