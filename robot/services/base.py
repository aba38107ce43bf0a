"""What every service of the stack shares: its loop, its connections and its faults.

A service is one process (seed Section 6.2: "each module runs as an independent
process").  It holds a client session to the stack's hub and a liveliness token
``robot/alive/<component>``; events are Zenoh puts on the connection's key, method
calls are Zenoh queries to the callee's queryable, and the caller announces each
call it makes on ``<key>/@trace`` (the ``calls`` observer: the seed's "calls m every
n ms" checks the caller, and in the SAM a call connection is an output of the
caller).  Zenoh callbacks only store or enqueue; all work happens in the main loop
at the service's rate, holding the service's work lock.

Fault injection (``robot/<component>/@fault``, JSON ``{"kind": ...}``), served by a
thread of its own so that it answers while the work is stuck; the queryable exists
only when the stack runs in simulation (``$MBD_ROBOT_SIMULATION``), and only the
control identities may query it (:data:`robot.keys.ACCESS`):

* ``deadlock``: a thread takes the work lock and never gives it back; the process
  lives, its liveliness token stays, its work stops (seed Section 6.5);
* ``spawn`` with ``count``: run ``count`` processes in all, by forking helper
  processes with the service's own command line (plus ``--helper``), so the
  ``processes`` observer sees a wrong number;
* ``exit`` with ``code``: the process ends at once (a crash).

SIGTERM or SIGINT end the loop and the process cleanly, deadlocked or not.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

import zenoh

from robot.keys import CALL_KEYS, EVENT_KEYS, SIMULATION_ENV, alive_key, fault_key
from robot.transport import open_client

try:  # the observers package defines the trace convention
    from observers.session import trace_key
except ImportError:  # pragma: no cover - only before the observers package lands

    def trace_key(key: str) -> str:
        return f"{key.rstrip('/')}/@trace"


__all__ = ["Service", "Inbox", "Received", "run_service", "FRESH"]

#: An input is fresh when its last sample is at most this old (seconds).
FRESH = 0.35


@dataclass
class Received:
    """The last sample of a subscribed key: its decoded payload and when it came (monotonic)."""

    value: Any
    at: float


class Inbox:
    """Latest samples of subscribed keys; Zenoh callbacks write, the loop reads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: dict[str, Received] = {}
        self._counts: dict[str, int] = {}
        self._queues: dict[str, list[Any]] = {}

    def store(self, name: str, value: Any) -> None:
        with self._lock:
            self._latest[name] = Received(value, time.monotonic())
            self._counts[name] = self._counts.get(name, 0) + 1
            if name in self._queues:
                pending = self._queues[name]
                pending.append(value)
                del pending[:-200]  # bounded: a stuck loop does not grow it forever

    def keep_all(self, name: str) -> None:
        """Also queue every sample of ``name`` for :meth:`drain`."""
        with self._lock:
            self._queues.setdefault(name, [])

    def drain(self, name: str) -> list[Any]:
        """Every queued sample of ``name`` since the last drain, oldest first."""
        with self._lock:
            pending = self._queues.get(name, [])
            self._queues[name] = []
            return pending

    def get(self, name: str) -> Received | None:
        with self._lock:
            return self._latest.get(name)

    def fresh(self, name: str, max_age: float = FRESH) -> Any | None:
        """The latest value if it is at most ``max_age`` seconds old, else None."""
        got = self.get(name)
        if got is None or time.monotonic() - got.at > max_age:
            return None
        return got.value

    def count(self, name: str) -> int:
        with self._lock:
            return self._counts.get(name, 0)


def _die_with_parent() -> None:
    """In a helper child: get SIGKILL when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)
    except OSError:
        pass


class Service:
    """Base of every service: subclasses set ``component`` and ``rate_hz`` and write :meth:`step`."""

    component = "?"
    module = "?"
    rate_hz = 10.0

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self.inbox = Inbox()
        self.stopping = threading.Event()
        self._work = threading.Lock()
        self._calls: queue.SimpleQueue[tuple[Callable[[Any], Any], zenoh.Query]] = queue.SimpleQueue()
        self._faults: queue.SimpleQueue[zenoh.Query] = queue.SimpleQueue()
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._keep: list[object] = []
        self._helpers: list[subprocess.Popen[bytes]] = []
        self.cycles = 0
        self.simulation = os.environ.get(SIMULATION_ENV) == "1"
        if self.simulation:
            self._keep.append(session.declare_queryable(fault_key(self.component), self._faults.put))
        self._token = session.liveliness().declare_token(alive_key(self.component))
        if self.simulation:
            threading.Thread(target=self._fault_loop, name=f"{self.component}-faults", daemon=True).start()

    # -- connections -------------------------------------------------------
    def subscribe(self, name: str, key: str | None = None, every: bool = False) -> None:
        """Keep the latest sample of a connection (by SAM name) or a raw key in the inbox.

        ``every`` also queues every sample for :meth:`Inbox.drain`.
        """
        expression = key or EVENT_KEYS[name]
        if every:
            self.inbox.keep_all(name)

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                self.inbox.store(name, json.loads(sample.payload.to_bytes()))
            except ValueError:
                pass

        self._keep.append(self.session.declare_subscriber(expression, on_sample))

    def publish(self, name: str, value: dict[str, Any]) -> None:
        """Publish one event of an event connection of this service."""
        publisher = self._publishers.get(name)
        if publisher is None:
            publisher = self._publishers[name] = self.session.declare_publisher(EVENT_KEYS[name])
        value.setdefault("t", round(time.time(), 3))
        value.setdefault("seq", self.cycles)
        publisher.put(json.dumps(value))

    def call(
        self,
        name: str,
        request: dict[str, Any],
        on_reply: Callable[[Any], None] | None = None,
        announce: bool = True,
    ) -> None:
        """Call a method (a call connection by SAM name) without waiting; announce the call."""
        key = CALL_KEYS[name]

        def handler(reply: zenoh.Reply) -> None:
            if on_reply is not None and reply.ok is not None:
                try:
                    on_reply(json.loads(reply.ok.payload.to_bytes()))
                except ValueError:
                    pass

        self.session.get(key, handler=handler, payload=json.dumps(request), timeout=0.5)
        if announce:
            trace = {"caller": self.component, "at": time.time(), **request}
            self.session.put(trace_key(key), json.dumps(trace))

    def serve(self, name: str, handler: Callable[[Any], Any]) -> None:
        """Answer a method (call connection by SAM name) from the loop: ``handler(request) -> reply``."""

        def on_query(query: zenoh.Query) -> None:
            self._calls.put((handler, query))

        self._keep.append(self.session.declare_queryable(CALL_KEYS[name], on_query))

    # -- the loop ----------------------------------------------------------
    def step(self) -> None:
        """One cycle of the service's work (runs holding the work lock)."""

    def close(self) -> None:
        """Release what the subclass holds (called once, after the loop)."""

    def run(self) -> None:
        period = 1.0 / self.rate_hz
        next_at = time.monotonic()
        while not self.stopping.is_set():
            if not self._work.acquire(timeout=0.1):
                continue  # deadlocked: the process lives, the work does not
            try:
                self._answer_calls()
                self.step()
                self.cycles += 1
            finally:
                self._work.release()
            next_at += period
            delay = next_at - time.monotonic()
            if delay > 0:
                self.stopping.wait(delay)
            else:
                next_at = time.monotonic()
        self.close()
        for helper in self._helpers:
            helper.kill()
            helper.wait()

    def _answer_calls(self) -> None:
        while True:
            try:
                handler, query = self._calls.get_nowait()
            except queue.Empty:
                return
            try:
                request = json.loads(query.payload.to_bytes()) if query.payload else {}
                query.reply(query.key_expr, json.dumps(handler(request)))
            except (ValueError, TypeError, KeyError) as error:
                query.reply_err(json.dumps({"error": str(error)}))
            finally:
                query.drop()  # type: ignore[no-untyped-call]

    # -- faults ------------------------------------------------------------
    def _fault_loop(self) -> None:
        while not self.stopping.is_set():
            try:
                query = self._faults.get(timeout=0.2)
            except queue.Empty:
                continue
            request: dict[str, Any] = {}
            try:
                request = json.loads(query.payload.to_bytes()) if query.payload else {}
                answer = self.inject(str(request.get("kind", "")), request)
                query.reply(query.key_expr, json.dumps(answer))
            except (ValueError, TypeError) as error:
                query.reply(query.key_expr, json.dumps({"ok": False, "error": str(error)}))
            finally:
                query.drop()  # type: ignore[no-untyped-call]
            if request.get("kind") == "exit":
                os._exit(int(request.get("code", 1)))

    def inject(self, kind: str, request: dict[str, Any]) -> dict[str, Any]:
        """Carry out one software fault; returns the answer to the injector."""
        if kind == "deadlock":
            threading.Thread(target=self._deadlock, name=f"{self.component}-deadlock", daemon=True).start()
            return {"ok": True, "component": self.component, "fault": "deadlock"}
        if kind == "spawn":
            count = int(request.get("count", 2))
            if count < 1:
                raise ValueError("spawn needs a count of at least 1")
            extra = count - 1 - len(self._helpers)
            for _ in range(max(0, extra)):
                self._helpers.append(
                    subprocess.Popen(
                        [sys.executable, "-m", self.module, *sys.argv[1:], "--helper"],
                        stdin=subprocess.DEVNULL,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                        preexec_fn=_die_with_parent,
                    )
                )
            while len(self._helpers) > count - 1:
                helper = self._helpers.pop()
                helper.kill()
                helper.wait()
            return {"ok": True, "component": self.component, "fault": "spawn", "processes": 1 + len(self._helpers)}
        if kind == "exit":
            return {"ok": True, "component": self.component, "fault": "exit"}
        raise ValueError(f"unknown software fault {kind!r} (known: deadlock, spawn, exit)")

    def _deadlock(self) -> None:
        self._work.acquire()
        # never released: the work lock is held until the process ends
        self.stopping.wait()


def _helper_main() -> int:
    """A spawned helper: idle until the parent is gone."""
    parent = os.getppid()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    while os.getppid() == parent:
        time.sleep(0.5)
    return 0


def run_service(factory: Callable[[zenoh.Session], Service], argv: list[str] | None = None) -> int:
    """The ``main`` of a service module: parse ``--endpoint``, run until SIGTERM/SIGINT."""
    args_in = sys.argv[1:] if argv is None else argv
    if "--helper" in args_in:
        return _helper_main()
    parser = argparse.ArgumentParser()
    parser.add_argument("--endpoint", default=None, help="Zenoh endpoint of the stack's hub")
    args, _ = parser.parse_known_args(args_in)
    session = open_client(args.endpoint, role="stack")
    try:
        service = factory(session)
        stop = lambda *_: service.stopping.set()  # noqa: E731
        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
        service.run()
    finally:
        session.close()  # type: ignore[no-untyped-call]
    return 0
