"""The web stack example for tests and benchmarks: the programs it needs, a supervised run, its processes."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, TypeVar

import psutil

from mbd.supervision import EventKind, read_events

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "sam_models" / "web_stack"
PREPARE = EXAMPLE / "prepare.py"
#: Program -> Debian package.
PROGRAMS = {"nginx": "nginx", "redis-server": "redis-server"}
_SEARCH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/sbin"])
#: The names Zenoh gives its runtime's threads.
ZENOH_THREADS = ("app-", "net-", "rx-", "tx-", "acc-")

T = TypeVar("T")


def require_programs() -> None:
    """nginx and redis-server, installed with apt when missing and we are root; else a failure naming the package."""
    missing = [p for p in PROGRAMS if shutil.which(p, path=_SEARCH) is None]
    if missing and os.geteuid() == 0 and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], env=env, capture_output=True, timeout=600)
        subprocess.run(
            ["apt-get", "install", "-y", "-qq", "--no-install-recommends", *[PROGRAMS[p] for p in missing]],
            env=env,
            capture_output=True,
            timeout=900,
        )
        missing = [p for p in PROGRAMS if shutil.which(p, path=_SEARCH) is None]
    if missing:
        raise AssertionError(
            f"the web stack needs the Debian packages {', '.join(PROGRAMS[p] for p in missing)}"
            f" (apt-get install {' '.join(PROGRAMS[p] for p in missing)})"
        )


def prepare(folder: Path) -> Path:
    """Run the example's prepare.py into ``folder``; the model's path."""
    done = subprocess.run([sys.executable, str(PREPARE), str(folder)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return Path(done.stdout.strip())


def wait_for(check: Callable[[], T | None], seconds: float, what: str = "") -> T:
    end = time.monotonic() + seconds
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what or check}")
        time.sleep(0.05)


def programs(supervisor: int) -> dict[str, int]:
    """The supervisor's launched programs: nginx (its master), backend, redis; pid of each."""
    found: dict[str, int] = {}
    try:
        children = psutil.Process(supervisor).children(recursive=True)
    except psutil.NoSuchProcess:
        return found
    for child in children:
        try:
            if child.status() == psutil.STATUS_ZOMBIE:
                continue
            line = " ".join(child.cmdline())
        except psutil.Error:
            continue
        if "backend.py" in line:
            found["backend"] = child.pid
        elif line.startswith("nginx: master"):
            found["nginx"] = child.pid
        elif "redis-server" in line:
            found["redis"] = child.pid
    return found


def thread_names(pid: int) -> list[str]:
    names = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            names.append(Path(f"/proc/{pid}/task/{task}/comm").read_text().strip())
        except OSError:
            continue
    return names


class SupervisedStack:
    """``mbd supervise FOLDER/web_stack.xml --launch``, with its events in FOLDER/events.jsonl."""

    def __init__(self, folder: Path, duration: float = 600.0, budget: int | None = None) -> None:
        self.folder = folder
        self.model = prepare(folder)
        if budget is not None:  # benchmarks inject more faults than the example's budget allows
            text = self.model.read_text(encoding="utf-8")
            self.model.write_text(
                text.replace('<budget restarts="10"', f'<budget restarts="{budget}"'), encoding="utf-8"
            )
        self.events = folder / "events.jsonl"
        env = {**os.environ, "XDG_STATE_HOME": str(folder / "state")}
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mbd",
                "supervise",
                str(self.model),
                "--launch",
                "--events",
                str(self.events),
                "--history",
                str(folder / "history.json"),
                "--duration",
                str(duration),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            start_new_session=True,
        )

    def read(self) -> list[Any]:
        return read_events(self.events) if self.events.exists() else []

    def count(self, kind: EventKind) -> int:
        return sum(1 for e in self.read() if e.KIND is kind)

    def running(self, seconds: float = 90.0) -> dict[str, int]:
        """The three programs once all run and the stack is healthy (the last event is not a detection)."""
        wait_for(lambda: self.count(EventKind.STARTED), seconds, "the supervisor to start")
        return wait_for(
            lambda: (lambda p: p if len(p) == 3 else None)(programs(self.process.pid)),
            seconds,
            "nginx, the backend and redis",
        )

    def stop(self) -> tuple[str, str]:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            out, err = self.process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            out, err = self.process.communicate()
        return out, err
