"""Observers that probe an ordinary program (HTTP, TCP, a command): the shared timing and worker.

Beyond the seed's Section 6.3, whose observers watched the CORBA event channel and
the process table: a stack of programs that speak no Zenoh (a reverse proxy, a web
backend, a key-value store) is observed by asking it, as a load balancer's health
check does.  Every ``period-ms`` a probe runs, bounded by ``timeout-ms``; its
outcome (true: the program answered as expected) is one reading, filtered by the
start-up grace and the debounce of every observer (:class:`mbd.observers.observer.ValueFilter`).

A probe never runs on the monitor's loop: each observer owns one worker thread
(:class:`ProbeWorker`) that runs its probe and only enqueues the outcome
(:meth:`Observer.notify`); :meth:`ProbeObserver.shutdown` stops the worker and joins
it (a probe is bounded by its timeout, so the join is too).  The reading is unknown
before the first outcome, and again when no outcome came for
:data:`STALE_PERIODS` periods plus timeouts (a worker starved on a loaded machine is
no verdict).
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, ClassVar, Mapping

from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer, after

__all__ = ["ProbeObserver", "ProbeWorker", "Outcome", "STALE_PERIODS", "JOIN_MARGIN"]

#: No outcome for this many (period + timeout) makes the reading unknown.
STALE_PERIODS = 4
#: Seconds beyond the probe's timeout that :meth:`ProbeWorker.close` waits for the thread.
JOIN_MARGIN = 2.0

#: A probe's outcome: whether the program answered as expected, and why not (one line).
Outcome = tuple[bool, str]


class ProbeWorker:
    """One thread that runs ``probe()`` every ``period`` seconds and hands each outcome to ``deliver``."""

    def __init__(
        self, name: str, probe: Callable[[], Outcome], deliver: Callable[[Outcome], None], period: float, timeout: float
    ) -> None:
        self.probe = probe
        self.deliver = deliver
        self.period = period
        self.timeout = timeout
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self._run, name=f"mbd-probe-{name}"[:60], daemon=True)

    def start(self) -> None:
        self.thread.start()

    def _run(self) -> None:
        while not self.stopping.is_set():
            began = time.monotonic()
            try:
                outcome = self.probe()
            except Exception as problem:  # a probe that raises is a failed probe, never a dead worker
                outcome = (False, f"{type(problem).__name__}: {problem}")
            if self.stopping.is_set():
                return
            self.deliver(outcome)
            self.stopping.wait(max(0.0, self.period - (time.monotonic() - began)))

    def close(self) -> None:
        """Stop and join (the running probe ends within its timeout)."""
        self.stopping.set()
        if self.thread.is_alive() and self.thread is not threading.current_thread():
            self.thread.join(self.timeout + JOIN_MARGIN)


class ProbeObserver(Observer):
    """Base of the ``http``, ``tcp`` and ``command`` kinds.

    Subclasses add their own attributes, configure in ``__init__`` and implement
    :meth:`probe` (run on the worker thread, bounded by :attr:`timeout`).
    Yields ``correct(<connection>)``, or ``correct_processes(<component>)`` with
    ``component``.
    """

    attributes: ClassVar[frozenset[str]] = frozenset({"connection", "component", "period-ms", "timeout-ms"})
    #: Default ``period-ms`` and ``timeout-ms``.
    DEFAULT_PERIOD_MS: ClassVar[float] = 500.0
    DEFAULT_TIMEOUT_MS: ClassVar[float] = 300.0

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        has_component = self.optional("component") is not None
        if has_component == (self.optional("connection") is not None):
            raise self.error(f"<observer kind={self.kind!r}> needs exactly one of connection or component")
        if has_component:
            self.atoms = self.single_atom(f"correct_processes({self.component_name()})")
        else:
            self.atoms = self.single_atom(f"correct({self.connection_name()})")
        self.period = self.number("period-ms", self.DEFAULT_PERIOD_MS, positive=True) / 1000.0
        self.timeout = self.number("timeout-ms", self.DEFAULT_TIMEOUT_MS, positive=True) / 1000.0
        if self.timeout > 60.0:
            raise self.error(f"timeout-ms={self.timeout * 1000:g} is over the limit of 60000")
        self.worker: ProbeWorker | None = None
        self.last_at: float | None = None
        self.fresh: bool | None = None
        #: Why the last probe failed ("" after a success): shown by ``mbd observe`` users in logs.
        self.reason = ""
        self.probes = 0

    def needs_session(self) -> bool:
        return False

    def probe(self) -> Outcome:
        """One probe: (answered as expected, why not).  Runs on the worker thread."""
        raise NotImplementedError

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        self.shutdown()
        self.last_at = None
        self.fresh = None
        notify = self.notify
        self.worker = ProbeWorker(
            self.name, self.probe, lambda outcome: notify("probe", outcome), self.period, self.timeout
        )
        self.worker.start()

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        if kind != "probe":
            return
        ok, reason = payload
        self.probes += 1
        self.reason = reason
        self.last_at = at if self.last_at is None or at > self.last_at else self.last_at
        self.fresh = bool(ok)

    def stale_after(self) -> float:
        """Seconds without an outcome after which the reading is unknown."""
        return STALE_PERIODS * (self.period + self.timeout)

    def read(self, now: float) -> Mapping[str, bool | None]:
        if self.fresh is not None:  # a new outcome: one reading
            verdict, self.fresh = self.fresh, None
            return {atom: verdict for atom in self.atoms}
        if self.last_at is not None and now > self.last_at + self.stale_after():
            return {atom: None for atom in self.atoms}
        return {}

    def next_change(self, now: float) -> float:
        if self.last_at is None:
            return float("inf")  # only an outcome changes it
        stale = self.last_at + self.stale_after()
        return after(stale) if now <= stale else float("inf")

    def latency(self) -> float:
        """A change shows at the next probe, which may take its whole timeout."""
        return self.period + self.timeout

    def shutdown(self) -> None:
        worker, self.worker = self.worker, None
        if worker is not None:
            worker.close()
        super().shutdown()
