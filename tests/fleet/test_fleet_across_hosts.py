"""Three robots and a base station, each on a host of its own, their routers linked with TLS.

Hosts are network namespaces this test makes (:class:`tests.fleet.deploy.Star`):
each robot runs ``mbd robot --namespace rK`` (the small three-service robot of
``sam_models/fleet_robot.xml``) with its router linked to the base station's
(``mbd router``), and its own ``mbd supervise --namespace rK``; the base station
runs ``mbd fleet --format json``.  A fault on robot 2 is diagnosed and repaired on
robot 2 only, and the fleet view follows it within a second of the supervisor's
events; robot 1's supervisor identity cannot control robot 2; cutting robot 3's
link shows robot 3 unknown within 5 s, and healthy again once the link is back.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from mbd.security.pki import init_security

from .deploy import MODEL, Process, Star, cannot, fleet_records, last_health, mbd, state_env

REASON = cannot()
pytestmark = [pytest.mark.live, pytest.mark.skipif(REASON is not None, reason=REASON or "")]
PORT = 17850
KINDS = ("detection", "diagnosis", "plan", "repair-started", "repair", "escalation")


@pytest.fixture
def star() -> Iterator[Star]:
    with Star(3) as made:
        yield made


def _after(records: list[dict[str, Any]], kind: str, since: float) -> dict[str, Any] | None:
    return next((r for r in records if r.get("kind") == kind and r["at"] >= since), None)


@pytest.mark.timeout(900)
def test_a_fault_on_robot_2_is_repaired_there_and_the_base_station_follows_every_robot(
    star: Star, tmp_path: Path
) -> None:
    security = init_security(tmp_path / "pki", hosts=list(star.base_address.values()), robots=star.robots)
    local = f"tcp/127.0.0.1:{PORT}"  # every host's own loopback
    started: list[Process] = []

    def run(host: str, name: str, *argv: str) -> Process:
        process = Process([*star.on(host), *mbd(*argv)], state_env(tmp_path / host, security), tmp_path / f"{name}.log")
        started.append(process)
        return process

    try:
        base = run(
            "base",
            "base",
            "router",
            "--listen",
            local,
            *[f"--listen=tls/{a}:{PORT}" for a in star.base_address.values()],
            "--log-dir",
            str(tmp_path / "base"),
        )
        base.wait_line("router on", 60)
        robots = {
            r: run(
                r,
                f"robot-{r}",
                "robot",
                "--model",
                str(MODEL),
                "--namespace",
                r,
                "--listen",
                local,
                "--link",
                f"tls/{star.base_address[r]}:{PORT}",
                "--log-dir",
                str(tmp_path / r),
                "--start-timeout",
                "150",
            )
            for r in star.robots
        }
        for robot in robots.values():
            robot.wait_line("robot stack", 180)
        fleet = run("base", "fleet", "fleet", "--connect", local, "--format", "json")
        supervisors = {
            r: run(
                r, f"supervise-{r}", "supervise", str(MODEL), "--namespace", r, "--connect", local, "--format", "json"
            )
            for r in star.robots
        }
        for r in star.robots:
            fleet.wait_for(lambda _: last_health(fleet, r) == "healthy", 120, f"{r} healthy in the fleet view")
        time.sleep(2.0)

        # robot 1's supervisor identity cannot control robot 2, whichever way it asks
        refused = subprocess.run(
            [*star.on("r1"), *mbd("inject", "deadlock", "WM", "--endpoint", local, "--namespace", "r2")],
            env={**state_env(tmp_path / "r1", security), "MBD_IDENTITY": "supervisor-r1"},
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert refused.returncode != 0, refused.stdout

        # a fault on robot 2: diagnosed and repaired there only
        fault_at = time.time()
        injected = subprocess.run(
            [*star.on("r2"), *mbd("inject", "deadlock", "WM", "--endpoint", local, "--namespace", "r2")],
            env=state_env(tmp_path / "r2", security),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert injected.returncode == 0, injected.stderr
        two = supervisors["r2"]
        detection = two.wait_for(lambda e: _after(e, "detection", fault_at), 120, "detection on r2")
        diagnosis = two.wait_for(lambda e: _after(e, "diagnosis", fault_at), 120, "diagnosis on r2")
        repair = two.wait_for(lambda e: _after(e, "repair", fault_at), 120, "repair on r2")
        recovered = two.wait_for(lambda e: _after(e, "recovered", fault_at), 120, "recovery on r2")
        assert diagnosis["diagnoses"] == [["WM"]]
        assert repair["outcome"] == "repaired" and repair["started"] == ["WM"]
        for other in ("r1", "r3"):
            assert [e["kind"] for e in supervisors[other].seen() if e["kind"] in KINDS and e["at"] >= fault_at] == []

        # the fleet view: robot 2 unhealthy, then healthy, each within 1 s of its supervisor's event
        records = fleet.wait_for(
            lambda _: [
                r for r in fleet_records(fleet, "r2") if r["at"] >= recovered["at"] and r["health"] == "healthy"
            ],
            30,
            "r2 healthy again in the fleet view",
        )
        unhealthy = next(r for r in fleet_records(fleet, "r2") if r["health"] == "unhealthy" and r["at"] >= fault_at)
        assert unhealthy["at"] - detection["at"] <= 1.0, (unhealthy, detection)
        assert records[0]["at"] - recovered["at"] <= 1.0, (records[0], recovered)
        assert records[0]["repairs"] == 1 and records[0]["diagnosis"] == [["WM"]]
        assert all(r["health"] != "unhealthy" for r in fleet.seen() if r["robot"] != "r2" and r["at"] >= fault_at)

        # cutting robot 3's link: unknown within 5 s, healthy again when it returns
        star.link("r3", up=False)
        cut_at = time.time()
        unknown = fleet.wait_for(
            lambda _: next(
                (r for r in fleet_records(fleet, "r3") if r["at"] >= cut_at and r["health"] == "unknown"), None
            ),
            10,
            "r3 unknown after its link is cut",
        )
        assert unknown["at"] - cut_at <= 5.0, unknown
        time.sleep(2.0)
        star.link("r3", up=True)
        back_at = time.time()
        fleet.wait_for(
            lambda _: next(
                (r for r in fleet_records(fleet, "r3") if r["at"] >= back_at and r["health"] == "healthy"), None
            ),
            60,
            "r3 healthy again once its link is back",
        )
        assert last_health(fleet, "r1") == "healthy" and last_health(fleet, "r2") == "healthy"
    finally:
        for process in reversed(started):
            process.stop()
