"""What every service of the stack shares: its loop, its connections and its faults.

A service is one process (seed Section 6.2: "each module runs as an independent
process").  It holds a client session to the stack's hub and a liveliness token
``robot/alive/<component>``; events are Zenoh puts on the connection's key, method
calls are Zenoh queries to the callee's queryable, and the caller announces each
call it makes on ``<key>/@trace`` (the ``calls`` observer: the seed's "calls m every
n ms" checks the caller, and in the SAM a call connection is an output of the
caller).  Zenoh callbacks only store or enqueue; all work happens in the main loop
at the service's rate, holding the service's work lock.

Method calls and fault requests go through :mod:`mbd.rpc`: a call is queued in a
bounded queue (:data:`CALL_QUEUE`; a full queue refuses, so a deadlocked service does
not gather calls without end) and answered from the loop; a malformed request is
answered with an error and the service goes on.  Subscribed samples are parsed with
the same limits, and a cycle that raises is reported on stderr and the loop goes on.

Fault injection (``robot/<component>/@fault``, JSON ``{"kind": ...}``) exists only
when the stack runs in simulation (``MBD_ROBOT_SIMULATION=1``, which the simulated
stack sets), and only the control identities may query it (Zenoh access control,
:data:`mbd.robot.keys.ACCESS`); it is served by a thread of its own (queue of
:data:`FAULT_QUEUE`) so that it answers while the work is stuck:

* ``deadlock``: a thread takes the work lock and never gives it back; the process
  lives, its liveliness token stays, its work stops (seed Section 6.5);
* ``spawn`` with ``count`` (1 to :data:`MAX_SPAWN`): run ``count`` processes in all, by forking helper
  processes with the service's own command line (plus ``--helper``), so the
  ``processes`` observer sees a wrong number;
* ``exit`` with ``code`` (0 to 255): the process ends once the answer is sent (a crash).

SIGTERM or SIGINT end the loop and the process cleanly, deadlocked or not.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import zenoh

from mbd.robot.keys import CALL_KEYS, EVENT_KEYS, SIMULATION_ENV, alive_key, fault_key
from mbd.robot.pacing import Pacer
from mbd.robot.transport import open_client
from mbd.rpc import MAX_REPLY_BYTES, Answer, BadRequest, RequestServer, call_nowait, get_int, parse_request

try:  # the observers package defines the trace convention
    from mbd.observers.session import trace_key
except ImportError:  # pragma: no cover - only before the observers package lands

    def trace_key(key: str) -> str:
        return f"{key.rstrip('/')}/@trace"


__all__ = [
    "Service",
    "Inbox",
    "Received",
    "run_service",
    "FRESH",
    "CALL_QUEUE",
    "FAULT_QUEUE",
    "MAX_SPAWN",
    "INBOX_QUEUE",
]

#: An input is fresh when its last sample is at most this old (seconds).
FRESH = 0.35
#: Method calls a service queues for its loop before it refuses new ones.
CALL_QUEUE = 32
#: Fault requests queued for the fault thread before new ones are refused.
FAULT_QUEUE = 8
#: Most processes a ``spawn`` fault may run for one component.
MAX_SPAWN = 8
#: Samples of one key an inbox keeps for :meth:`Inbox.drain` (older ones are dropped).
INBOX_QUEUE = 200
#: Failed cycles reported on stderr before the service stops reporting them.
MAX_REPORTED_FAILURES = 20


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
                del pending[:-INBOX_QUEUE]  # bounded: a stuck loop does not grow it forever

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
    """Base of every service: subclasses set ``component`` (and ``rate_hz`` if not 10 Hz) and write :meth:`step`."""

    component = "?"
    rate_hz = 10.0

    def __init__(self, session: zenoh.Session) -> None:
        self.session = session
        self.inbox = Inbox()
        self.stopping = threading.Event()
        self._work = threading.Lock()
        self._calls = RequestServer(session, f"{self.component}-calls", capacity=CALL_QUEUE, threaded=False)
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._keep: list[object] = []
        self._helpers: list[subprocess.Popen[bytes]] = []
        self._failures = 0
        self._malformed: set[str] = set()
        self.cycles = 0
        self._faults: RequestServer | None = None
        if os.environ.get(SIMULATION_ENV) == "1":
            self._faults = RequestServer(session, f"{self.component}-faults", capacity=FAULT_QUEUE)
            self._faults.route(fault_key(self.component), self._fault)
        self._token = session.liveliness().declare_token(alive_key(self.component))

    @property
    def module(self) -> str:
        """The module this service runs as (``python -m MODULE``), also under ``-m`` where it is ``__main__``."""
        name = type(self).__module__
        spec = getattr(sys.modules.get(name), "__spec__", None)
        return spec.name if spec is not None else name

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
                self.inbox.store(name, parse_request(sample.payload.to_bytes(), MAX_REPLY_BYTES))
            except BadRequest:
                pass  # not an event of this stack: dropped

        self._keep.append(self.session.declare_subscriber(expression, on_sample))

    def each(self, name: str, handle: Callable[[Any], None]) -> None:
        """Take every queued sample of ``name`` (:meth:`Inbox.drain`), one at a time: a sample that
        cannot be handled (a field missing or of the wrong type) is dropped, said once per run of
        such samples on stderr, and the cycle goes on with the others."""
        for value in self.inbox.drain(name):
            try:
                handle(value)
            except Exception as error:  # noqa: BLE001 - a malformed sample must not stop the service's work
                if name not in self._malformed:
                    self._malformed.add(name)
                    print(
                        f"{self.component}: a {name} sample cannot be read ({type(error).__name__}: {error}): dropped",
                        file=sys.stderr,
                        flush=True,
                    )
            else:
                self._malformed.discard(name)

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
        call_nowait(self.session, key, request, 0.5, on_reply)
        if announce:
            trace = {"caller": self.component, "at": time.time(), **request}
            self.session.put(trace_key(key), json.dumps(trace))

    def serve(self, name: str, handler: Callable[[Any], Any]) -> None:
        """Answer a method (call connection by SAM name) from the loop: ``handler(request) -> reply``."""

        self._calls.route(CALL_KEYS[name], handler)

    # -- the loop ----------------------------------------------------------
    def step(self) -> None:
        """One cycle of the service's work (runs holding the work lock)."""

    def close(self) -> None:
        """Release what the subclass holds (called once, after the loop)."""

    def run(self) -> None:
        pacer = Pacer(self.rate_hz, self.stopping)
        while not self.stopping.is_set():
            if not self._work.acquire(timeout=0.1):
                continue  # deadlocked: the process lives, the work does not
            try:
                self._calls.poll()
                self.step()
                self.cycles += 1
            except Exception as error:  # noqa: BLE001 - one bad cycle (a malformed sample) must not end the service
                self._report_failure(error)
            finally:
                self._work.release()
            pacer.wait()
        self._calls.close()
        if self._faults is not None:
            self._faults.close()
        self.close()
        for helper in self._helpers:
            helper.kill()
            helper.wait()

    def _report_failure(self, error: Exception) -> None:
        self._failures += 1
        if self._failures <= MAX_REPORTED_FAILURES:
            print(
                f"{self.component}: cycle {self.cycles} failed: {type(error).__name__}: {error}",
                file=sys.stderr,
                flush=True,
            )

    # -- faults ------------------------------------------------------------
    def _fault(self, request: dict[str, Any]) -> Mapping[str, Any] | Answer:
        kind = request.get("kind", "")
        if not isinstance(kind, str):
            raise BadRequest("field 'kind' must be a string")
        answer = self.inject(kind, request)
        if kind == "exit":
            code = get_int(request, "code", 1, 0, 255)
            return Answer(answer, then=lambda: os._exit(code))
        return answer

    def inject(self, kind: str, request: dict[str, Any]) -> dict[str, Any]:
        """Carry out one software fault; returns the answer to the injector."""
        if kind == "deadlock":
            threading.Thread(target=self._deadlock, name=f"{self.component}-deadlock", daemon=True).start()
            return {"ok": True, "component": self.component, "fault": "deadlock"}
        if kind == "spawn":
            count = get_int(request, "count", 2, 1, MAX_SPAWN)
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
            get_int(request, "code", 1, 0, 255)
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
        session.close()
    return 0
