"""A deployment for tests and benchmarks: `mbd robot` and `mbd supervise` as real processes,
on one host or on two hosts made of network namespaces (``ip netns``, a veth pair with
addresses of its own; every packet stays between the two namespaces or on loopback).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import psutil

from mbd.repair.local_process import stop_process_group

MODEL = Path(__file__).resolve().parents[2] / "sam_models" / "msl.xml"


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


class Hosts:
    """Two hosts, ``a`` (10.231.N.1) and ``b`` (10.231.N.2), joined by a veth pair; a context manager."""

    def __init__(self, tag: str | None = None) -> None:
        tag = tag or f"{os.getpid() % 100000}"
        self.names = {"a": f"mbd{tag}a", "b": f"mbd{tag}b"}
        subnet = 1 + os.getpid() % 250
        self.address = {"a": f"10.231.{subnet}.1", "b": f"10.231.{subnet}.2"}
        self._made: list[str] = []
        self._link = f"mbd{tag}v"

    @staticmethod
    def cannot() -> str | None:
        """Why namespaces cannot be made here (None: they can)."""
        if os.geteuid() != 0:
            return "network namespaces need root (ip netns add)"
        if shutil.which("ip") is None:
            return "network namespaces need the ip command (iproute2)"
        probe = f"mbdprobe{os.getpid() % 100000}"
        made = _ip("netns", "add", probe)
        if made.returncode != 0:
            return f"ip netns add failed: {made.stderr.strip()}"
        _ip("netns", "del", probe)
        return None

    def __enter__(self) -> Hosts:
        try:
            for host in ("a", "b"):
                self._check(_ip("netns", "add", self.names[host]))
                self._made.append(self.names[host])
            self._check(_ip("link", "add", f"{self._link}a", "type", "veth", "peer", "name", f"{self._link}b"))
            for host in ("a", "b"):
                ns, dev = self.names[host], f"{self._link}{host}"
                self._check(_ip("link", "set", dev, "netns", ns))
                self._check(_ip("-n", ns, "addr", "add", f"{self.address[host]}/30", "dev", dev))
                self._check(_ip("-n", ns, "link", "set", dev, "up"))
                self._check(_ip("-n", ns, "link", "set", "lo", "up"))
        except BaseException:
            self.__exit__()
            raise
        return self

    @staticmethod
    def _check(done: subprocess.CompletedProcess[str]) -> None:
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(done.args)}: {done.stderr.strip()}")

    def __exit__(self, *exc: object) -> None:
        for ns in reversed(self._made):
            _ip("netns", "del", ns)  # takes the veth pair with it
        self._made.clear()

    def on(self, host: str) -> list[str]:
        """The prefix that runs a command on ``host``."""
        return ["ip", "netns", "exec", self.names[host]]


def mbd(*args: str) -> list[str]:
    return [sys.executable, "-m", "mbd", *args]


def _stop(process: subprocess.Popen[Any], grace: float = 30.0) -> None:
    if process.poll() is None:
        stop_process_group(process, grace)


class Robot:
    """``mbd robot --listen ENDPOINT`` on a host; up once it says so.

    On a loaded machine a component may miss the stack's start deadline; the stack
    then stops everything and exits, and :meth:`wait_up` starts it once more.
    """

    def __init__(
        self, prefix: Sequence[str], endpoint: str, env: dict[str, str], log_dir: Path, security: Path | None = None
    ) -> None:
        self.argv = [*prefix, *mbd("robot", "--listen", endpoint, "--log-dir", str(log_dir), "--start-timeout", "150")]
        if security is not None:
            self.argv += ["--security", str(security)]
        self.endpoint = endpoint
        self.env = env
        self.log_dir = log_dir
        self.output: list[str] = []
        self.process = self._launch()

    def _launch(self) -> subprocess.Popen[str]:
        return subprocess.Popen(
            self.argv,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def wait_up(self, timeout: float = 180.0, attempts: int = 2) -> None:
        for attempt in range(attempts):
            if attempt:
                _stop(self.process)
                self.process = self._launch()
            assert self.process.stdout is not None
            deadline = time.monotonic() + timeout
            for line in self.process.stdout:
                self.output.append(line)
                if "robot stack up" in line:
                    threading.Thread(target=self._drain, daemon=True).start()
                    return
                if time.monotonic() > deadline:
                    break
        raise RuntimeError(f"the stack did not come up: {''.join(self.output)[-2000:]}")

    def _drain(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.output.append(line)

    def stop(self) -> None:
        _stop(self.process)


@dataclass
class Supervisor:
    """``mbd supervise MODEL --connect ENDPOINT --format json`` on a host; its events as they come."""

    prefix: Sequence[str]
    endpoint: str
    env: dict[str, str]
    security: Path | None = None
    events: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        argv = [
            *self.prefix,
            *mbd("supervise", str(MODEL), "--connect", self.endpoint, "--observers", "robot-stack", "--format", "json"),
        ]
        if self.security is not None:
            argv += ["--security", str(self.security)]
        self._lock = threading.Lock()
        self.process = subprocess.Popen(
            argv,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            try:
                event = json.loads(line)
            except ValueError:
                continue
            with self._lock:
                self.events.append(event)

    def seen(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self.events)

    def wait_for(self, test: Callable[[list[dict[str, Any]]], Any], timeout: float, what: str) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = test(self.seen())
            if found:
                return found
            if self.process.poll() is not None:
                break
            time.sleep(0.1)
        stderr = ""
        if self.process.poll() is not None and self.process.stderr is not None:
            stderr = self.process.stderr.read()
        kinds = [e["kind"] for e in self.seen() if e["kind"] != "observation"]
        raise AssertionError(f"no {what} within {timeout:g} s; events {kinds[-20:]} {stderr[-1500:]}")

    def stop(self) -> None:
        _stop(self.process)


def latest_values(events: list[dict[str, Any]]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for event in events:
        if event["kind"] == "observation":
            values[event["atom"]] = event["value"]
    return values


def all_correct(events: list[dict[str, Any]]) -> bool:
    """Every software observation known and correct (the processes' too)."""
    values = latest_values(events)
    software = {a: v for a, v in values.items() if a.startswith("correct")}
    return (
        len(software) >= 10
        and all(v is True for v in software.values())
        and any(a.startswith("correct_processes(") for a in software)
    )


def wait_healthy(supervisor: Supervisor, settle: float = 3.0, timeout: float = 120.0) -> None:
    """Until the supervisor has seen every software observation correct for ``settle`` seconds."""
    since: list[float] = []

    def steady(events: list[dict[str, Any]]) -> bool:
        if not all_correct(events):
            since.clear()
            return False
        if not since:
            since.append(time.monotonic())
        return time.monotonic() - since[0] >= settle

    supervisor.wait_for(steady, timeout, "steady healthy observations")


@dataclass(frozen=True)
class Cycle:
    """One deadlocked MO, from the fault to the supervisor's recovery (Unix seconds)."""

    fault_at: float
    diagnosis_at: float
    repaired_at: float
    recovered_at: float
    diagnoses: list[list[str]]
    stopped: list[str]
    started: list[str]

    @property
    def fault_to_healthy(self) -> float:
        return self.recovered_at - self.fault_at

    @property
    def diagnosis_to_repaired(self) -> float:
        return self.repaired_at - self.diagnosis_at


def deadlock_mo(
    supervisor: Supervisor,
    inject_prefix: Sequence[str],
    endpoint: str,
    env: dict[str, str],
    security: Path | None = None,
    timeout: float = 120.0,
) -> Cycle:
    """Deadlock MO through ``mbd inject`` and wait for the supervisor's diagnosis, repair and recovery."""
    argv = [*inject_prefix, *mbd("inject", "deadlock", "MO", "--endpoint", endpoint)]
    if security is not None:
        argv += ["--security", str(security)]
    before = len(supervisor.seen())
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    fault_at = time.time()  # the fault is in once inject has its answer

    def after(kind: str) -> Callable[[list[dict[str, Any]]], dict[str, Any] | None]:
        def find(events: list[dict[str, Any]]) -> dict[str, Any] | None:
            return next((e for e in events[before:] if e["kind"] == kind), None)

        return find

    diagnosis = supervisor.wait_for(after("diagnosis"), timeout, "diagnosis")
    repair = supervisor.wait_for(after("repair"), timeout, "repair")
    recovered = supervisor.wait_for(after("recovered"), timeout, "recovery")
    return Cycle(
        fault_at,
        diagnosis["at"],
        repair.get("done_at") or repair["at"],
        recovered["at"],
        diagnosis["diagnoses"],
        repair["stopped"],
        repair["started"],
    )


def supervisor_usage(supervisor: Supervisor, seconds: float) -> dict[str, float]:
    """CPU (percent of one core) and RSS (MiB) of the supervisor process over ``seconds``."""
    process = psutil.Process(supervisor.process.pid)
    start_cpu = sum(process.cpu_times()[:2])
    start = time.monotonic()
    time.sleep(seconds)
    cpu = sum(process.cpu_times()[:2]) - start_cpu
    return {
        "cpu_percent": round(100.0 * cpu / (time.monotonic() - start), 2),
        "rss_mb": round(process.memory_info().rss / 2**20, 1),
    }


def state_env(folder: Path) -> dict[str, str]:
    """The environment of one host: its own state folder, no inherited security."""
    (folder / "mbd").mkdir(parents=True, exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k not in ("MBD_SECURITY", "MBD_IDENTITY", "MBD_ROBOT_ENDPOINT")}
    env["XDG_STATE_HOME"] = str(folder)
    return env
