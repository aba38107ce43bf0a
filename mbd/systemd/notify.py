"""The sd_notify protocol (sd_notify(3)) without libsystemd: one datagram per message.

systemd starts a ``Type=notify`` service with ``NOTIFY_SOCKET`` naming a Unix
datagram socket (a path, or an abstract name written with a leading ``@``).  The
service sends newline-separated ``KEY=value`` assignments to it:

- ``READY=1`` once it is ready (for the supervisor: the stack answers and every
  observer has reported once; for the stack: every service is up);
- ``STATUS=...`` a one-line status that ``systemctl status`` shows;
- ``WATCHDOG=1`` at least every ``WATCHDOG_USEC`` microseconds while
  ``WatchdogSec=`` is set; systemd kills and (with ``Restart=on-failure``)
  restarts a service whose pings stop.  The pings must come from the work loop
  itself, so that a wedged loop stops them: :meth:`Notifier.keepalive` is called
  by the loop on every turn and sends at half the interval, as sd_watchdog_enabled(3)
  recommends;
- ``STOPPING=1`` when it begins to shut down.

``WATCHDOG_PID`` names the process the watchdog is meant for; another process
(a child that inherited the environment) does not ping.  :meth:`Notifier.from_environment`
removes the variables from ``os.environ`` by default, as ``sd_notify(unset_environment=1)``
does, so that the services a launcher starts never speak for it.

Sending is best effort and never blocks (``MSG_DONTWAIT``): a full or vanished
socket costs one dropped message, never the supervisor.
"""

from __future__ import annotations

import os
import threading
import time
from typing import TYPE_CHECKING, Callable, Mapping, MutableMapping

if TYPE_CHECKING:
    import socket

__all__ = ["Notifier", "NOTIFY_VARIABLES"]

#: The environment variables of the protocol.
NOTIFY_VARIABLES = ("NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID")


def _address(value: str) -> str | bytes | None:
    if value.startswith("@"):
        return b"\0" + value[1:].encode()
    if value.startswith("/"):
        return value
    return None  # vsock and other forms are not used by a service's manager here


class Notifier:
    """Messages to the service manager; every method is a no-op when none is listening.

    ``socket_path`` is ``NOTIFY_SOCKET``'s value; ``watchdog_usec`` the
    ``WATCHDOG_USEC`` interval (None or 0: no watchdog).
    """

    def __init__(
        self,
        socket_path: str | None = None,
        watchdog_usec: int | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._address = _address(socket_path) if socket_path else None
        self.watchdog_interval = (watchdog_usec / 1e6) if watchdog_usec else None
        self.clock = clock
        self._socket: socket.socket | None = None
        self._lock = threading.Lock()
        self._last_ping: float | None = None
        self._last_status: str | None = None
        self.ready_sent = False
        self.dropped = 0

    @classmethod
    def from_environment(
        cls,
        environ: MutableMapping[str, str] | None = None,
        *,
        unset: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> Notifier:
        """The notifier systemd's environment describes (a silent one outside systemd)."""
        env: MutableMapping[str, str] = os.environ if environ is None else environ
        path = env.get("NOTIFY_SOCKET") or None
        usec = _watchdog_usec(env)
        if unset:
            for name in NOTIFY_VARIABLES:
                env.pop(name, None)
        return cls(path, usec, clock=clock)

    @property
    def enabled(self) -> bool:
        """A service manager listens."""
        return self._address is not None

    # -- messages ----------------------------------------------------------------
    def send(self, *assignments: str) -> bool:
        """Send ``KEY=value`` lines as one datagram; True when it left."""
        if self._address is None or not assignments:
            return False
        import socket  # only under systemd: a supervisor without it never holds the module

        data = "\n".join(a.replace("\n", " ") for a in assignments).encode()
        with self._lock:
            try:
                if self._socket is None:
                    self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
                self._socket.sendto(data, socket.MSG_DONTWAIT, self._address)
                return True
            except OSError:
                self.dropped += 1
                return False

    def ready(self, status: str | None = None) -> bool:
        """``READY=1`` (once), with a status line."""
        if self.ready_sent:
            return False
        self.ready_sent = True
        lines = ["READY=1"]
        if status is not None:
            lines.append(f"STATUS={status}")
            self._last_status = status
        return self.send(*lines)

    def status(self, text: str) -> bool:
        """``STATUS=text`` when it changed."""
        if text == self._last_status:
            return False
        self._last_status = text
        return self.send(f"STATUS={text}")

    def stopping(self, status: str | None = None) -> bool:
        """``STOPPING=1``."""
        return self.send("STOPPING=1", *([f"STATUS={status}"] if status else []))

    def keepalive(self, now: float | None = None) -> bool:
        """``WATCHDOG=1`` when half the watchdog interval has passed since the last ping."""
        if self.watchdog_interval is None or self._address is None:
            return False
        now = self.clock() if now is None else now
        if self._last_ping is not None and now - self._last_ping < self.watchdog_interval / 2:
            return False
        self._last_ping = now
        return self.send("WATCHDOG=1")

    def next_ping_in(self, now: float | None = None) -> float | None:
        """Seconds until :meth:`keepalive` sends again (0: now); None without a watchdog."""
        if self.watchdog_interval is None or self._address is None:
            return None
        if self._last_ping is None:
            return 0.0
        now = self.clock() if now is None else now
        return max(0.0, self._last_ping + self.watchdog_interval / 2 - now)

    def close(self) -> None:
        with self._lock:
            if self._socket is not None:
                self._socket.close()
                self._socket = None


def _watchdog_usec(env: Mapping[str, str]) -> int | None:
    """``WATCHDOG_USEC`` when it is meant for this process (``WATCHDOG_PID`` unset or ours)."""
    text = env.get("WATCHDOG_USEC", "")
    pid = env.get("WATCHDOG_PID", "")
    if pid and pid != str(os.getpid()):
        return None
    if not text.isdigit():
        return None
    value = int(text)
    return value if value > 0 else None
