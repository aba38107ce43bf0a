"""A service manager's side of sd_notify for tests: a bound datagram socket and what arrived."""

from __future__ import annotations

import socket
import time
from pathlib import Path


class NotifySocket:
    """``NOTIFY_SOCKET`` bound in a test's folder; :meth:`messages` are the datagrams with their arrival times."""

    def __init__(self, folder: Path) -> None:
        self.path = str(folder / "notify.sock")
        self.socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.socket.bind(self.path)
        self.socket.settimeout(0.05)
        self.received: list[tuple[float, dict[str, str]]] = []

    def drain(self) -> None:
        while True:
            try:
                data = self.socket.recv(4096)
            except (TimeoutError, BlockingIOError):
                return
            fields = dict(line.split("=", 1) for line in data.decode().splitlines() if "=" in line)
            self.received.append((time.monotonic(), fields))

    def wait_for(self, key: str, value: str | None = None, timeout: float = 60.0) -> float:
        """The arrival time of the first message with ``key`` (equal to ``value``)."""
        end = time.monotonic() + timeout
        while True:
            for at, fields in self.received:
                if key in fields and (value is None or fields[key] == value):
                    return at
            if time.monotonic() > end:
                raise AssertionError(f"no {key} within {timeout} s; got {[f for _, f in self.received]}")
            self.drain()

    def times(self, key: str) -> list[float]:
        self.drain()
        return [at for at, fields in self.received if key in fields]

    def values(self, key: str) -> list[str]:
        self.drain()
        return [fields[key] for _, fields in self.received if key in fields]

    def close(self) -> None:
        self.socket.close()
