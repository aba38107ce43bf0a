"""The CAN observer: frames with an id arrive at least every n ms on a CAN bus.

Beyond the seed's Section 6.3 (which watched software only): the hardware side of
the robot talks CAN, and an encoder or motor controller that stops sending its
frames is a hardware fault (Chapter 7).  The bus is python-can's, opened from
the declaration (``virtual`` in tests, ``socketcand`` in the simulator,
``socketcan`` on a robot).  Observers of one bus share it and one reader thread,
which only enqueues.  Yields ``correct(e)`` for the declared connection, with the
timing rule of the periodic observer (:class:`mbd.observers.periodic.EveryPeriod`).
"""

from __future__ import annotations

import logging
import socket
import threading
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # imported when a bus is opened: python-can costs memory a stack without CAN observers need not pay
    pass

from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock
from mbd.observers.periodic import EveryPeriod

__all__ = ["CanObserver", "SharedBus", "BUSES"]

BusKey = tuple[str, str, str | None, int | None, int | None]


def _probe_socketcand(host: str | None, port: int | None, timeout: float = 2.0) -> None:
    """Fail at once when no socketcand server listens (python-can retries for 10 s)."""
    if host is None or port is None:
        raise ValueError("interface 'socketcand' needs host and port")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as problem:
        raise ConnectionError(f"no socketcand server at {host}:{port}: {problem}") from None


class SharedBus:
    """One python-can bus and the thread that reads it for every observer on it."""

    def __init__(self, key: BusKey) -> None:
        interface, channel, host, port, bitrate = key
        options: dict[str, Any] = {"interface": interface, "channel": channel}
        if host is not None:
            options["host"] = host
        if port is not None:
            options["port"] = port
        if bitrate is not None:
            options["bitrate"] = bitrate
        self.key = key
        if interface == "socketcand":
            _probe_socketcand(host, port)
        quiet = logging.getLogger("can.interfaces.socketcand.socketcand")
        level = quiet.level
        quiet.setLevel(logging.ERROR)  # python-can logs every retry of its connect loop
        import can

        try:
            self.bus = can.Bus(**options)
        finally:
            quiet.setLevel(level)
        self.listeners: dict[int, list[CanObserver]] = {}
        self.users = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name=f"mbd-can-{interface}-{channel}", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                message = self.bus.recv(timeout=0.05)
            except Exception as problem:  # the bus went away: report, stop reading
                self.error = f"CAN bus {self.key[0]}:{self.key[1]} failed: {problem}"
                return
            if message is None or message.is_error_frame:
                continue
            for observer in self.listeners.get(message.arbitration_id, ()):
                observer.notify("frame")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        try:
            self.bus.shutdown()
        except Exception:
            pass


class _BusPool:
    """The buses open in this process, shared by key, closed with their last user."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._buses: dict[BusKey, SharedBus] = {}

    def attach(self, key: BusKey, observer: CanObserver) -> SharedBus:
        with self._lock:
            shared = self._buses.get(key)
            if shared is None:
                shared = self._buses[key] = SharedBus(key)
            listeners = dict(shared.listeners)  # copy: the reader thread iterates it
            listeners[observer.can_id] = [*listeners.get(observer.can_id, ()), observer]
            shared.listeners = listeners
            shared.users += 1
            return shared

    def detach(self, shared: SharedBus, observer: CanObserver) -> None:
        with self._lock:
            listeners = dict(shared.listeners)
            remaining = [o for o in listeners.get(observer.can_id, ()) if o is not observer]
            if remaining:
                listeners[observer.can_id] = remaining
            else:
                listeners.pop(observer.can_id, None)
            shared.listeners = listeners
            shared.users -= 1
            if shared.users <= 0:
                self._buses.pop(shared.key, None)
                shared.close()


#: The buses of this process.
BUSES = _BusPool()


class CanObserver(EveryPeriod):
    """``<observer kind="can" connection="e" interface="virtual" channel="c"
    can-id="0x101" period-ms="n"/>``."""

    kind: ClassVar[str] = "can"
    attributes: ClassVar[frozenset[str]] = frozenset(
        {"connection", "interface", "channel", "host", "port", "bitrate", "can-id", "period-ms"}
    )

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        if self.optional("connection") is not None:
            self.atoms = self.single_atom(f"correct({self.connection_name()})")
        else:
            self.atoms = (self.text("atom"),)
        self.interface = self.text("interface")
        self.channel = self.text("channel")
        self.host = self.optional("host")
        port = self.optional("port")
        self.port = self.integer("port", minimum=1) if port is not None else None
        bitrate = self.optional("bitrate")
        self.bitrate = self.integer("bitrate", minimum=1) if bitrate is not None else None
        self.can_id = self.integer("can-id", minimum=0)
        if self.can_id > 0x1FFFFFFF:
            raise self.error(f"can-id={self.text('can-id')!r} is not a CAN identifier")
        self._bus: SharedBus | None = None

    @property
    def bus_error(self) -> str | None:
        """Why the shared bus stopped reading, if it did."""
        return self._bus.error if self._bus is not None else None

    def needs_session(self) -> bool:
        return False

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        key: BusKey = (self.interface, self.channel, self.host, self.port, self.bitrate)
        try:
            self._bus = BUSES.attach(key, self)
        except Exception as problem:
            raise RuntimeError(
                f"cannot open CAN bus interface={self.interface!r} channel={self.channel!r}: {problem}"
            ) from problem

    def read(self, now: float) -> dict[str, bool | None]:
        if self._bus is not None and self._bus.error is not None:
            raise RuntimeError(self._bus.error)
        return dict(super().read(now))

    def shutdown(self) -> None:
        shared, self._bus = self._bus, None
        if shared is not None:
            BUSES.detach(shared, self)
