"""``mbd discover`` against a live plain Zenoh system of third-party programs
(examples/zenoh/node.py: no mbd, no credentials), then ``mbd supervise`` of the model it
wrote: a killed program is diagnosed by name."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

from mbd.observers.session import free_endpoint
from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

ROOT = Path(__file__).resolve().parents[2]
NODE = ROOT / "examples" / "zenoh" / "node.py"
MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]


def mbd(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MBD, *args], capture_output=True, text=True, timeout=timeout)


class System:
    """A router and the programs of examples/zenoh on a fresh loopback endpoint."""

    def __init__(self, folder: Path) -> None:
        self.endpoint = free_endpoint()
        self.folder = folder
        self.security = "none"  # third-party programs: no credentials
        self.processes: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, *args: str) -> None:
        self.processes[name] = popen_dying_with_parent(
            [sys.executable, str(NODE), *args],
            start_new_session=True,
            cwd=self.folder,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    def start_router(self) -> None:
        self.start("hub", "--router", self.endpoint, "--name", "hub")
        deadline = time.monotonic() + 20
        import socket

        port = int(self.endpoint.rsplit(":", 1)[1])
        while time.monotonic() < deadline:
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    return
            time.sleep(0.1)
        raise AssertionError(f"the example router did not listen on {self.endpoint}")

    def start_nodes(self) -> None:
        e = self.endpoint
        self.start(
            "sensor",
            "--connect",
            e,
            "--name",
            "sensor",
            "--token",
            "demo/alive/sensor",
            "--publish",
            "demo/sensor/scan@20",
            "--publish",
            "demo/sensor/status@2",
        )
        self.start(
            "filter",
            "--connect",
            e,
            "--name",
            "filter",
            "--token",
            "demo/alive/filter",
            "--publish",
            "demo/filter/cloud@10",
        )
        self.start("logger", "--connect", e, "--name", "logger", "--token", "demo/alive/logger")

    def kill(self, name: str) -> None:
        stop_process_group(self.processes.pop(name), timeout=0.1)

    def close(self) -> None:
        for name in list(self.processes):
            self.kill(name)


@pytest.fixture
def system(tmp_path: Path) -> Iterator[System]:
    running = System(tmp_path)
    try:
        running.start_router()
        yield running
    finally:
        running.close()


def discover(system: System, *extra: str, duration: float = 4.0) -> subprocess.CompletedProcess[str]:
    return mbd(
        "discover", "--connect", system.endpoint, "--security", system.security, "--duration", f"{duration:g}", *extra
    )


def test_discovered_model_validates_with_the_measured_rates_and_supervision_names_a_killed_program(
    system: System, tmp_path: Path
) -> None:
    system.start_nodes()
    time.sleep(2.0)  # the programs connect and start publishing
    model = tmp_path / "demo.xml"
    found = discover(system, "-o", str(model), duration=6.0)
    assert found.returncode == 0, found.stderr
    assert found.stdout == "" and "3 components" in found.stderr
    text = model.read_text(encoding="utf-8")
    checked = mbd("validate", str(model))
    assert checked.returncode == 0, checked.stderr

    for key, hz in (("demo/sensor/scan", 20), ("demo/sensor/status", 2), ("demo/filter/cloud", 10)):
        line = next(row for row in text.splitlines() if f'key="{key}"' in row)
        measured = float(re.search(r"([0-9.]+) Hz measured", line).group(1))  # type: ignore[union-attr]
        assert abs(measured - hz) <= 0.25 * hz, line
        name = re.search(r'name="([^"]+)"', line).group(1)  # type: ignore[union-attr]
        period = int(re.search(rf'connection="{re.escape(name)}" period-ms="(\d+)"', text).group(1))  # type: ignore[union-attr]
        assert 3000 / hz <= period <= 4 * 3000 / hz, (key, period)
    for component in ("sensor", "filter", "logger"):
        assert f'<observer kind="liveliness" component="{component}" token="demo/alive/{component}"/>' in text
        assert f'<observer kind="processes" component="{component}"' in text

    events = tmp_path / "supervise.out"
    with events.open("w") as out:
        supervisor = popen_dying_with_parent(
            [
                *MBD,
                "supervise",
                str(model),
                "--connect",
                system.endpoint,
                "--security",
                system.security,
                "--launcher",
                "none",
                "--history",
                str(tmp_path / "history.json"),
                "--duration",
                "40",
            ],
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + 20
        while "started:" not in events.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(3.0)  # past every observer's grace: the healthy system diagnoses nothing
        assert "diagnosis:" not in events.read_text(), events.read_text()
        system.kill("sensor")
        deadline = time.monotonic() + 25
        while not re.search(r"diagnosis: \{sensor\}", events.read_text()) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert re.search(r"diagnosis: \{sensor\}", events.read_text()), events.read_text()
    finally:
        stop_process_group(supervisor, timeout=5)


def test_discover_without_o_prints_the_model_on_standard_output(system: System) -> None:
    system.start("solo", "--connect", system.endpoint, "--publish", "solo/beat@5")
    time.sleep(1.5)
    found = discover(system, duration=2.0)
    assert found.returncode == 0, found.stderr
    assert (
        '<connection name="beat" kind="event" key="solo/beat"/>' in found.stdout.replace("solo.beat", "beat")
        or 'key="solo/beat"' in found.stdout
    )
    assert found.stdout.startswith("<?xml")


def test_a_system_that_shows_nothing_is_one_line_and_exit_4(system: System) -> None:
    found = discover(system, duration=1.0)
    assert found.returncode == 4, found
    assert found.stdout == "" and len(found.stderr.splitlines()) == 1
    assert system.endpoint in found.stderr and "saw no key and no liveliness token" in found.stderr


def test_nothing_listening_is_one_line_and_exit_4(tmp_path: Path) -> None:
    endpoint = free_endpoint()
    found = mbd("discover", "--connect", endpoint, "--security", "none", "--duration", "1")
    assert found.returncode == 4, found
    assert len(found.stderr.splitlines()) == 1 and endpoint in found.stderr


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--connect", "not an endpoint"], "--connect"),
        (
            ["--connect", "tcp/127.0.0.1:7447", "-o", "/nonexistent-folder/m.xml"],
            "-o /nonexistent-folder/m.xml: no folder",
        ),
        (["--duration", "0"], "--duration 0 must be greater than 0"),
        (["--domain", "3"], "--domain is for ROS 2 systems"),
        (["--ros2", "--domain", "999"], "--domain 999 is not a ROS 2 domain (0 to 232)"),
        (["--name", "1 bad"], "is not a model name"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: list[str], fragment: str) -> None:
    found = mbd("discover", "--security", "none", *args)
    assert found.returncode == 2, found
    assert found.stdout == "" and len(found.stderr.splitlines()) == 1
    assert fragment in found.stderr and "Traceback" not in found.stderr


def test_an_unwritable_output_file_is_refused_before_the_watch(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    target = folder / "m.xml"
    target.write_text("keep")
    target.chmod(0o444)
    import os

    if os.geteuid() == 0:  # root writes anywhere: a folder in place of the file is refused all the same
        target.chmod(0o644)
        target.unlink()
        target.mkdir()
        fragment = "is a folder"
    else:
        fragment = "not writable"
    started = time.monotonic()
    found = mbd("discover", "--connect", "tcp/127.0.0.1:7447", "-o", str(target), "--duration", "30")
    assert found.returncode == 2 and fragment in found.stderr and len(found.stderr.splitlines()) == 1
    assert time.monotonic() - started < 25
