"""Observers placed beside the data: a monitor in the hub that sends only changes.

The seed's monitoring loop (Section 6.3) checks every observer on a regular basis; it
does not say where the observers run.  Run in the supervisor's process, every sample
the observers watch crosses the network to it (about 90 a second on the idle robot
stack), and receiving them costs more than everything else the supervisor does.  An
:class:`ObserverAgent` runs the same :class:`~mbd.observers.monitor.Monitor` inside the
process that already has the data (the stack's Zenoh router), and publishes only the
changes of the observation atoms, each with the time it was observed, in the order the
monitor emits them; :class:`mbd.observers.agent_source.AgentSource` is the supervisor's side.

Wire format (JSON, key expressions under ``prefix``):

- ``<prefix>/state`` (queryable): asking it *attaches* a supervisor; the agent sets its
  monitor up on first attach and answers ``{"agent", "seq", "at", "fingerprint",
  "atoms", "values", "settle", "tick", "problems"}``: every atom in declaration order
  and its value now (``null``: unknown), and the settle time of each atom
  (:meth:`Monitor.settle_times`).
- ``<prefix>/changes`` (published): ``{"agent", "seq", "at", "changes": [[at, atom,
  value], ...]}`` once per tick with changes, and a heartbeat with no changes every
  ``heartbeat`` seconds; ``seq`` counts messages, so a receiver that misses one asks
  for the state again.  ``at`` is seconds since the monitor was set up.

Start-up grace and unknown values are the monitor's (docs/observers.md): the agent sets
its monitor up when the first supervisor attaches, so a first supervisor sees exactly
what a monitor of its own would; a later one gets the current picture at once.  Once no
subscriber has matched ``<prefix>/changes`` for ``idle_after`` seconds the monitor is
shut down, and the agent costs nothing until the next attach.
"""

from __future__ import annotations

import json
import os
import queue
import threading
import time
from typing import TYPE_CHECKING, Any, Callable

from mbd.lazy import lazy_logger
from mbd.models.model import Model

if TYPE_CHECKING:
    from mbd.observers.monitor import Monitor

Clock = Callable[[], float]

__all__ = [
    "AgentCore",
    "ObserverAgent",
    "observers_fingerprint",
    "state_key",
    "changes_key",
    "paced_tick",
    "DEFAULT_HEARTBEAT",
    "DEFAULT_IDLE_AFTER",
    "DEFAULT_TICK",
]

_log = lazy_logger(__name__)  # logging is imported on the first message

#: Seconds between two messages on ``<prefix>/changes`` when nothing changes.
DEFAULT_HEARTBEAT = 1.0
#: Seconds without a subscriber after which the agent stops observing.
DEFAULT_IDLE_AFTER = 30.0
#: The monitor's tick when the host does not choose and the model declares no period.
DEFAULT_TICK = 0.1
#: The finest tick a model's periods pace the agent at.
MIN_TICK = 0.02
#: A periodic check's loss is reported within its period plus one tick: a tick of
#: ``period / TICKS_PER_PERIOD`` reports it within 1.4 periods (docs/observers.md).
TICKS_PER_PERIOD = 2.5


def paced_tick(model: Model) -> float:
    """The agent's tick for ``model``: its shortest ``period-ms`` over :data:`TICKS_PER_PERIOD`,
    within :data:`MIN_TICK` and :data:`DEFAULT_TICK` (the latter when no observer declares a period).

    Each tick wakes the agent's thread and drains every subscription, the larger part of what
    the agent costs the hub beside the samples themselves: a model whose shortest period is
    250 ms needs no 20 Hz tick to report a loss within 1.5 periods, and one of 50 ms gets a
    finer tick than 20 Hz.
    """
    periods = []
    for declaration in model.observers:
        text = declaration.attributes.get("period-ms")
        try:
            period = float(text) / 1000.0 if text is not None else 0.0
        except ValueError:
            continue  # the monitor says what is wrong with it when it sets the observer up
        if period > 0:
            periods.append(period)
    if not periods:
        return DEFAULT_TICK
    return min(DEFAULT_TICK, max(MIN_TICK, min(periods) / TICKS_PER_PERIOD))


def state_key(prefix: str) -> str:
    """The queryable a supervisor asks to attach: ``<prefix>/state``."""
    return f"{prefix.rstrip('/')}/state"


def changes_key(prefix: str) -> str:
    """Where the agent publishes the changes: ``<prefix>/changes``."""
    return f"{prefix.rstrip('/')}/changes"


def observers_fingerprint(model: Model) -> str:
    """A model's ``<observer>`` declarations (their attributes, in order) as canonical JSON.

    The agent and a supervisor compare it: equal fingerprints mean the same observers
    configured the same way, so the same atoms with the same semantics.  Locations
    (file and line) do not count.  The whole text rather than a digest: it is sent once
    per attach, and a digest would load hashlib's OpenSSL into the supervisor (4 MB).
    """
    declared = [sorted(d.attributes.items()) for d in model.observers]
    return json.dumps(declared, separators=(",", ":"), ensure_ascii=True)


class AgentCore:
    """The agent without threads or Zenoh: attach, step at ``now``, messages out.

    ``make_monitor()`` builds the monitor (not yet set up); ``session`` is what its
    observers subscribe on.  Tests drive it with a fake clock.
    """

    def __init__(
        self,
        make_monitor: Callable[[], Monitor],
        session: Any,
        fingerprint: str,
        *,
        clock: Clock = time.monotonic,
        heartbeat: float = DEFAULT_HEARTBEAT,
    ) -> None:
        self.make_monitor = make_monitor
        self.session = session
        self.fingerprint = fingerprint
        self.clock = clock
        self.heartbeat = heartbeat
        #: Tells receivers apart a restarted agent from the one they attached to.
        self.agent_id = os.urandom(6).hex()
        self.monitor: Monitor | None = None
        self.seq = 0
        self._last_sent = float("-inf")
        self._reported_problems = 0

    @property
    def observing(self) -> bool:
        return self.monitor is not None

    def _at(self, now: float) -> float:
        started = self.monitor.started_at if self.monitor is not None else None
        return round(now - (started if started is not None else now), 6)

    def attach(self, now: float | None = None) -> dict[str, Any]:
        """Set the monitor up if it is not, and return the state message."""
        if self.monitor is None:
            monitor = self.make_monitor()
            monitor.setup(self.session)
            self.monitor = monitor
            self._last_sent = float("-inf")
        monitor = self.monitor
        at_now = self.clock() if now is None else now
        return {
            "agent": self.agent_id,
            "seq": self.seq,
            "at": self._at(at_now),
            "fingerprint": self.fingerprint,
            "atoms": monitor.atoms,
            "values": [monitor.values[a] for a in monitor.atoms],
            "settle": monitor.settle_times(),
            "tick": monitor.tick,
            "problems": list(monitor.problems),
        }

    def step(self, now: float) -> dict[str, Any] | None:
        """Evaluate the monitor at ``now``; the message to publish, or None."""
        monitor = self.monitor
        if monitor is None:
            return None
        pump = getattr(self.session, "pump", None)
        if callable(pump):  # the samples that arrived since the last step, with their arrival times
            pump()
        changes = monitor.step(now)
        if not changes and now - self._last_sent < self.heartbeat:
            return None
        self.seq += 1
        self._last_sent = now
        message: dict[str, Any] = {
            "agent": self.agent_id,
            "seq": self.seq,
            "at": self._at(now),
            "changes": [[round(c.at, 6), c.atom, c.value] for c in changes],
        }
        problems = monitor.problems[self._reported_problems :]
        if problems:
            self._reported_problems = len(monitor.problems)
            message["problems"] = problems
        return message

    def detach_all(self) -> None:
        """Stop observing (nobody listens); the next :meth:`attach` starts afresh."""
        if self.monitor is not None:
            self.monitor.shutdown()
            self.monitor = None
            self._reported_problems = 0


class ObserverAgent:
    """An :class:`AgentCore` on a Zenoh session, with a thread of its own.

    ``ObserverAgent(model, session, prefix=...)``, then :meth:`start` and :meth:`stop`.
    ``model`` may be a function that loads it: a host then pays for reading the model
    and importing the observers only when a supervisor first attaches.  ``narrow``
    adapts the observers to the host (its own processes, for example), ``scope`` names the
    stack whose processes they count; the fingerprint
    is the model's as declared, what a supervisor of the same model file computes.
    ``tick`` left out, the model's periods pace the monitor (:func:`paced_tick`).
    """

    def __init__(
        self,
        model: Model | Callable[[], Model],
        session: Any,
        *,
        prefix: str,
        tick: float | None = None,
        heartbeat: float = DEFAULT_HEARTBEAT,
        idle_after: float = DEFAULT_IDLE_AFTER,
        narrow: Callable[[Model], Model] | None = None,
        clock: Clock = time.monotonic,
        pump: bool = True,
        scope: Any = None,
    ) -> None:
        self._model = model
        #: The stack whose processes the process observers count (:class:`mbd.observers.processes.StackScope`).
        self.scope = scope
        #: Fetch the samples at each tick (:mod:`mbd.observers.pumped`) instead of a callback per sample.
        self.pump = pump
        self.narrow = narrow
        self.prefix = prefix.rstrip("/")
        self.tick = tick
        self.heartbeat = heartbeat
        self.idle_after = idle_after
        self.clock = clock
        self.session = session
        self._core: AgentCore | None = None
        self._queries: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._publisher: Any = None
        self._queryable: Any = None
        self._unmatched_since: float | None = None

    @property
    def core(self) -> AgentCore:
        """The agent's core, built (the model read) on first use."""
        if self._core is None:
            from mbd.observers.monitor import Monitor
            from mbd.observers.pumped import PumpClock, PumpedSession

            model = self._model if isinstance(self._model, Model) else self._model()
            observed = self.narrow(model) if self.narrow is not None else model
            if self.tick is None:
                self.tick = paced_tick(observed)
            tick = self.tick
            clock: Clock = self.clock
            session = self.session
            if self.pump:
                clock = PumpClock(self.clock)
                session = PumpedSession(self.session, clock)
            scope = self.scope
            self._core = AgentCore(
                lambda: Monitor(observed, tick=tick, clock=clock, scope=scope),
                session,
                observers_fingerprint(model),
                clock=self.clock,
                heartbeat=self.heartbeat,
            )
        return self._core

    def start(self) -> None:
        """Serve ``<prefix>/state`` and publish on ``<prefix>/changes`` from a thread of its own.

        The thread first reads the model and imports the observers (so that an attach is
        answered at once), then waits for one; nothing is subscribed before it.
        """
        self._publisher = self.session.declare_publisher(changes_key(self.prefix))
        self._queryable = self.session.declare_queryable(state_key(self.prefix), self._queries.put)
        self._thread = threading.Thread(target=self._run, name="mbd-observer-agent", daemon=True)
        self._thread.start()

    def _answer(self, query: Any, now: float) -> None:
        try:
            state = self.core.attach()
            self._unmatched_since = None
            query.reply(query.key_expr, json.dumps(state))
        except Exception as problem:  # a query that went away, or a monitor that failed to set up
            _log.info("observer agent: attach failed: %s: %s", type(problem).__name__, problem)
        finally:
            try:
                query.drop()
            except Exception:
                pass

    def _matched(self) -> bool:
        status = getattr(self._publisher, "matching_status", None)
        try:
            return bool(status.matching) if status is not None else True
        except Exception:
            return True

    def _run(self) -> None:
        try:
            _ = self.core  # read the model and import the observers now, not while a supervisor waits
        except Exception as problem:
            _log.warning("observer agent: %s: %s", type(problem).__name__, problem)
        next_tick = self.clock()
        next_check = next_tick
        while not self._stop.is_set():
            core = self._core
            observing = core is not None and core.observing
            # the sleep is the wait for a query: an attach is answered at once
            timeout = None if not observing else max(0.0, next_tick - self.clock())
            try:
                query = self._queries.get(timeout=timeout)
            except queue.Empty:
                query = None
            now = self.clock()
            if query is not None:
                if query is _STOP:
                    break
                self._answer(query, now)
                next_tick = now
                continue
            if core is None or not core.observing:
                continue
            message = core.step(now)
            if message is not None:
                try:
                    self._publisher.put(json.dumps(message, separators=(",", ":")))
                except Exception as problem:
                    _log.info("observer agent: publish failed: %s", problem)
            if now >= next_check:
                next_check = now + core.heartbeat
                if self._matched():
                    self._unmatched_since = None
                elif self._unmatched_since is None:
                    self._unmatched_since = now
                elif now - self._unmatched_since >= self.idle_after:
                    core.detach_all()
                    self._unmatched_since = None
            next_tick += self.tick if self.tick is not None else DEFAULT_TICK
            if next_tick < now:
                next_tick = now

    def stop(self) -> None:
        """End the thread and release the observers and declarations."""
        self._stop.set()
        self._queries.put(_STOP)
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self._core is not None:
            self._core.detach_all()
        for declared in (self._queryable, self._publisher):
            try:
                if declared is not None:
                    declared.undeclare()
            except Exception:
                pass
        self._queryable = self._publisher = None


_STOP = object()
