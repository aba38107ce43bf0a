"""A fleet for tests and benchmarks: a base station and robots as real processes.

:class:`Star` makes one network namespace per host (``ip netns``): the base station
``base`` and robots ``r1``..``rN``, each robot joined to the base station by a veth
pair of its own (``10.231.S.4k+1`` on the base station, ``10.231.S.4k+2`` on the
robot); every packet stays between those namespaces or on their loopback.
:class:`Process` is one ``mbd`` command whose JSON lines are kept as they come.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence, cast

from mbd.repair.local_process import popen_dying_with_parent, stop_process_group

MODEL = Path(__file__).resolve().parents[2] / "sam_models" / "fleet_robot.xml"


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


def _check(done: subprocess.CompletedProcess[str]) -> None:
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(done.args)}: {done.stderr.strip()}")


def cannot() -> str | None:
    """Why namespaces cannot be made here (None: they can)."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    if shutil.which("ip") is None:
        return "network namespaces need the ip command (iproute2)"
    return None


class Star:
    """A base station and ``robots`` robots, one network namespace each; a context manager."""

    def __init__(self, robots: int) -> None:
        tag = f"{os.getpid() % 100000}"
        subnet = 1 + (os.getpid() // 7) % 250
        self.robots = [f"r{k + 1}" for k in range(robots)]
        self.names = {"base": f"mbf{tag}b", **{r: f"mbf{tag}{r}" for r in self.robots}}
        self.base_address = {r: f"10.231.{subnet}.{4 * k + 1}" for k, r in enumerate(self.robots)}
        self.address = {r: f"10.231.{subnet}.{4 * k + 2}" for k, r in enumerate(self.robots)}
        self.device = {r: f"mbf{tag}{r}" for r in self.robots}  # the robot's end of its link
        self._made: list[str] = []

    def __enter__(self) -> Star:
        try:
            for ns in self.names.values():
                _check(_ip("netns", "add", ns))
                self._made.append(ns)
                _check(_ip("-n", ns, "link", "set", "lo", "up"))
            for robot in self.robots:
                near, far = f"{self.device[robot]}b", self.device[robot]
                _check(_ip("link", "add", near, "type", "veth", "peer", "name", far))
                for dev, ns, address in (
                    (near, self.names["base"], self.base_address[robot]),
                    (far, self.names[robot], self.address[robot]),
                ):
                    _check(_ip("link", "set", dev, "netns", ns))
                    _check(_ip("-n", ns, "addr", "add", f"{address}/30", "dev", dev))
                    _check(_ip("-n", ns, "link", "set", dev, "up"))
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        for ns in reversed(self._made):
            _ip("netns", "del", ns)  # takes the veth pairs with it
        self._made.clear()

    def on(self, host: str) -> list[str]:
        """The prefix that runs a command on ``host`` (``base`` or a robot)."""
        return ["ip", "netns", "exec", self.names[host]]

    def link(self, robot: str, up: bool) -> None:
        """Cut (``up=False``) or restore the robot's link to the base station."""
        _check(_ip("-n", self.names[robot], "link", "set", self.device[robot], "up" if up else "down"))


def mbd(*args: str) -> list[str]:
    return [sys.executable, "-m", "mbd", *args]


class Process:
    """One command as a child process group; its output lines, JSON lines parsed, as they come."""

    def __init__(self, argv: Sequence[str], env: dict[str, str], log: Path) -> None:
        self.argv = list(argv)
        self.lines: list[str] = []
        self.records: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self.log = log
        # dies with the test even when the test itself is killed (a timeout)
        self.process = cast(
            "subprocess.Popen[str]",
            popen_dying_with_parent(
                self.argv,
                env={**env, "PYTHONUNBUFFERED": "1"},
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                start_new_session=True,
            ),
        )
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        with open(self.log, "w", encoding="utf-8") as out:
            for line in self.process.stdout:
                out.write(line)
                out.flush()
                record = None
                if line.startswith("{"):
                    try:
                        record = json.loads(line)
                    except ValueError:
                        pass
                with self._lock:
                    self.lines.append(line)
                    if isinstance(record, dict):
                        record["seen_at"] = time.time()
                        self.records.append(record)

    def seen(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self.records)

    def text(self) -> str:
        with self._lock:
            return "".join(self.lines)

    def wait_for(self, test: Callable[[list[dict[str, Any]]], Any], timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = test(self.seen())
            if found:
                return found
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"no {what} within {timeout:g} s from {' '.join(self.argv[-8:])}: {self.text()[-2500:]}")

    def wait_line(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.text():
                return
            if self.process.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError(f"no line with {text!r} within {timeout:g} s: {self.text()[-2500:]}")

    def stop(self, grace: float = 20.0) -> None:
        if self.process.poll() is None:
            stop_process_group(self.process, grace)


def state_env(folder: Path, security: Path) -> dict[str, str]:
    """The environment of one host: its own state folder, the fleet's security file."""
    (folder / "mbd").mkdir(parents=True, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith("MBD_")}
    env["XDG_STATE_HOME"] = str(folder)
    env["MBD_SECURITY"] = str(security)
    return env


def fleet_records(fleet: Process, robot: str) -> list[dict[str, Any]]:
    return [r for r in fleet.seen() if r.get("robot") == robot]


def last_health(fleet: Process, robot: str) -> str | None:
    records = fleet_records(fleet, robot)
    return records[-1]["health"] if records else None
