"""The monitor: the observers of a model, evaluated together at a tick.

The seed's monitoring algorithm (Section 6.3): check every observer on a
regular basis and collect the observations ``OBS``.  Here the monitor owns the
observers built from a model's ``<observer>`` elements, sets them up on one Zenoh
session, and at every tick drains what their callbacks enqueued, evaluates them
and emits each change of an observation.  When several observers yield one atom
the observation is their conjunction (false if any is false, else unknown if
any is unknown).  An observer that raises while being set up or evaluated is
disabled and reported; its atoms become unknown unless another observer still
yields them.  The monitor never diagnoses: the supervisor does, from
:attr:`Monitor.values`.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from mbd.errors import ModelError
from mbd.models.model import Declaration, Model
from mbd.observers.observer import Clock, Observer
from mbd.observers.processes import MatchingProcesses, StackScope
from mbd.observers.registry import Registry, load_registry
from mbd.observers.shared import SharedSubscriptions

__all__ = ["Change", "Monitor", "build_observers", "validate_observers", "conjunction", "DEFAULT_TICK"]

_log = logging.getLogger(__name__)

#: Seconds between two evaluations when the caller does not choose.
DEFAULT_TICK = 0.01


@dataclass(frozen=True)
class Change:
    """An observation changed: ``at`` seconds after the monitor was set up."""

    at: float
    atom: str
    value: bool | None

    def as_json(self) -> dict[str, Any]:
        return {"at": round(self.at, 3), "atom": self.atom, "value": self.value}


def conjunction(a: bool | None, b: bool | None) -> bool | None:
    """Three-valued and: false wins, then unknown, then true."""
    if a is False or b is False:
        return False
    if a is None or b is None:
        return None
    return True


def _where(declaration: Declaration) -> str:
    location = declaration.location
    if location is None:
        return "<model>"
    return f"{location.source}:{location.line}" if location.line else location.source


def build_observers(model: Model, registry: Registry | None = None) -> tuple[list[Observer], list[str]]:
    """The observers a model declares, and the problems of the ones left out.

    A declaration without ``kind`` or with a kind nobody registered is a
    :class:`ModelError`, as is a bad declaration of a known kind; a kind whose
    plugin failed to load, or a plugin that fails to construct with anything but
    a ``ModelError``, is left out and reported.
    """
    registry = registry if registry is not None else load_registry()
    observers: list[Observer] = []
    problems = list(registry.problems)
    for declaration in model.observers:
        kind = (declaration.attributes.get("kind") or "").strip()
        location = declaration.location
        source = location.source if location else model.source
        line = location.line if location else None
        if not kind:
            raise ModelError("<observer> needs the attribute 'kind'", source=source, line=line)
        cls = registry.get(kind)
        if cls is None:
            if kind in registry.broken:
                problems.append(f"{_where(declaration)}: observer of kind {kind!r} left out")
                continue
            raise ModelError(
                f"no observer kind {kind!r} (known kinds: {', '.join(sorted(registry.kinds))})",
                source=source,
                line=line,
            )
        try:
            observers.append(cls(declaration, model))
        except ModelError:
            raise
        except Exception as problem:
            problems.append(
                f"{_where(declaration)}: observer of kind {kind!r} failed to configure:"
                f" {type(problem).__name__}: {problem}: disabled"
            )
    return observers, problems


def validate_observers(model: Model) -> None:
    """Check every ``<observer>`` declaration of ``model`` (the ``mbd validate`` hook).

    Registered in the entry-point group ``mbd.validators``.  Each observer is
    configured, never set up: a bad declaration raises :class:`ModelError` at its
    file and line; a kind whose plugin is broken is logged as a warning, and so is a
    process count that is ambiguous now (a component no ``<launch>`` starts whose
    pattern matches processes of several stacks or sessions on this host).
    """
    observers, problems = build_observers(model)
    for problem in problems:
        _log.warning("%s", problem)
    for observer in observers:  # a component no launcher starts is matched on the whole host: say when two could
        matcher = getattr(observer, "matcher", None)
        if isinstance(matcher, MatchingProcesses) and not matcher.launched:
            matcher.pids()
            if matcher.ambiguous is not None:
                _log.warning("%s: %s", _where(observer.declaration), matcher.ambiguous)


class Monitor:
    """The observers of one model, evaluated together.

    ``with Monitor(model) as monitor: monitor.setup(session); monitor.run(5.0, print)``.
    ``clock`` is a monotonic clock (``time.monotonic``; tests pass a fake one and
    call :meth:`step` themselves).  ``scope`` is the stack watched: process observers
    count its processes only (:class:`~mbd.observers.processes.StackScope`).
    """

    def __init__(
        self,
        model: Model,
        registry: Registry | None = None,
        clock: Clock = time.monotonic,
        tick: float = DEFAULT_TICK,
        observers: Iterable[Observer] | None = None,
        lazy: bool = True,
        scope: StackScope | None = None,
    ) -> None:
        self.model = model
        #: Skip observers with no events before their ``wake_at`` (the same
        #: observations, less work); False evaluates every observer at every step.
        self.lazy = lazy
        self.clock = clock
        self.tick = tick
        if observers is None:
            built, problems = build_observers(model, registry)
        else:
            built, problems = list(observers), []
        self.observers: list[Observer] = built
        #: The stack whose processes the process observers count (None: every process on the host).
        self.scope = scope
        if scope is not None:
            for observer in built:
                use_stack = getattr(observer, "use_stack", None)
                if callable(use_stack):
                    use_stack(scope)
        self.active: list[Observer] = []
        #: The observers disabled (they raised), each with why, in the order they were.
        self.disabled: dict[Observer, str] = {}
        self.problems: list[str] = problems
        self._reported = 0
        self.values: dict[str, bool | None] = {atom: None for observer in built for atom in observer.atoms}
        self.started_at: float | None = None
        self._yielders: dict[str, list[Observer]] = {}
        for observer in built:
            for atom in observer.atoms:
                self._yielders.setdefault(atom, []).append(observer)
        self._failed: list[tuple[Observer, BaseException]] = []
        #: The session the observers were set up on (None: none) and the observers that
        #: subscribed through it (what :meth:`silence` speaks of).
        self.shared: SharedSubscriptions | None = None
        self.subscribing: list[Observer] = []

    @property
    def atoms(self) -> list[str]:
        """Every atom some observer yields, in declaration order."""
        return list(self.values)

    def known(self) -> dict[str, bool]:
        """The observations that are not unknown (what a diagnosis can use)."""
        return {atom: value for atom, value in self.values.items() if value is not None}

    def settle_times(self) -> dict[str, float]:
        """Per atom, the longest time its observers take to report a change in what they
        watch: latency, then ``debounce`` evaluations a tick apart, then one tick of the
        monitor's own loop.  The supervisor's adaptive stable window
        (:mod:`mbd.supervision.window`) waits for the slowest atom that could still change."""
        times: dict[str, float] = {}
        for observer in self.observers:
            if observer in self.disabled:
                continue
            need = observer.latency() + (observer.debounce + 1) * self.tick
            for atom in observer.atoms:
                times[atom] = max(times.get(atom, 0.0), need)
        return times

    def grace_until(self) -> float:
        """When the last observer's start-up grace ends (observations before it are no verdicts)."""
        if self.started_at is None:
            return float("inf")
        grace = max((o.grace_ms for o in self.active), default=0.0)
        return self.started_at + grace / 1000.0

    def _disable(self, observer: Observer, stage: str, problem: BaseException) -> None:
        reason = f"{type(problem).__name__}: {problem}"
        self.disabled[observer] = reason
        message = f"{_where(observer.declaration)}: observer {observer.name} raised during {stage}: {reason}: disabled"
        self.problems.append(message)
        _log.info("%s", message)
        if observer in self.active:
            self.active.remove(observer)
        try:
            observer.shutdown()
        except Exception:
            pass

    def setup(self, session: Any = None) -> None:
        """Set every observer up on ``session`` (None: observers that need none).

        Observers of one key share one Zenoh subscriber (:class:`~mbd.observers.session.SharedSubscriptions`).
        """
        self.started_at = self.clock()
        if session is not None and not isinstance(session, SharedSubscriptions):
            session = SharedSubscriptions(session)
        self.shared = session
        for observer in self.observers:
            before = len(session.tried) if session is not None else 0
            observer.on_problem = self.problems.append  # what it finds while observing is said here too
            try:
                observer.setup(session, self.clock)
            except Exception as problem:
                self._disable(observer, "setup", problem)
            else:
                self.active.append(observer)
                if session is not None and len(session.tried) > before:
                    self.subscribing.append(observer)

    def arrival_deadline(self) -> float | None:
        """When the slowest subscribing observer's period plus its grace has passed since
        :meth:`setup` (None: no observer subscribes to anything)."""
        if self.started_at is None or not self.subscribing:
            return None
        return self.started_at + max(o.latency() + o.grace_ms / 1000.0 for o in self.subscribing)

    def silence(self) -> str | None:
        """``connected but no key matched ...`` while nothing at all arrived on the keys the
        observers subscribed to; None once anything arrived (or nothing is subscribed)."""
        shared = self.shared
        if shared is None or not self.subscribing or shared.arrivals > 0:
            return None
        return f"connected but no key matched: no sample arrived on {', '.join(shared.tried)}"

    def wait_for_arrival(self, stop: threading.Event | None = None) -> str | None:
        """Wait until something arrives or :meth:`arrival_deadline` passes (without evaluating);
        :meth:`silence` then.  Returns at once when nothing is subscribed."""
        deadline = self.arrival_deadline()
        if deadline is None:
            return None
        stop = stop if stop is not None else threading.Event()
        while self.silence() is not None and not stop.is_set():
            left = deadline - self.clock()
            if left <= 0:
                break
            stop.wait(min(left, 0.01))
        return self.silence()

    def step(self, now: float | None = None) -> list[Change]:
        """Evaluate the active observers at ``now`` and return the changes.

        With :attr:`lazy`, an observer with an empty inbox, or whose queued events
        cannot change what it reports (:meth:`~mbd.observers.observer.Observer.events_matter`),
        is evaluated only once the clock reaches its ``wake_at`` (what it reported
        cannot have changed before), and only the atoms of observers whose values changed are merged
        again.
        """
        if now is None:
            now = self.clock()
        if self.started_at is None:
            self.started_at = now
        lazy = self.lazy
        dirty: set[str] = set()
        for observer in self.active:
            if lazy and now < observer.wake_at and (not observer.inbox or not observer.events_matter()):
                continue  # nothing can have changed since its last evaluation
            before = observer.values
            try:
                values = observer.evaluate(now)
            except Exception as problem:
                self._failed.append((observer, problem))
                continue
            if values != before:
                dirty.update(atom for atom, value in values.items() if before.get(atom, None) is not value)
        if self._failed:
            for failed, failure in self._failed:
                self._disable(failed, "evaluate", failure)
                dirty.update(failed.atoms)
            self._failed.clear()
        changes: list[Change] = []
        if not dirty:
            return changes
        current = self.values
        at = now - self.started_at
        for atom in current:  # declaration order
            if atom not in dirty:
                continue
            value: bool | None = None
            first = True
            for observer in self._yielders[atom]:
                if observer in self.disabled:
                    continue
                mine = observer.values.get(atom)
                value = mine if first else conjunction(value, mine)
                first = False
            if value is not current[atom]:
                current[atom] = value
                changes.append(Change(at, atom, value))
        return changes

    def new_problems(self) -> list[str]:
        """The problems not returned by an earlier call."""
        fresh = self.problems[self._reported :]
        self._reported = len(self.problems)
        return fresh

    def run(
        self,
        duration: float | None = None,
        on_change: Callable[[Change], None] | None = None,
        on_problem: Callable[[str], None] | None = None,
        stop: threading.Event | None = None,
    ) -> None:
        """Evaluate at every tick until ``duration`` seconds passed or ``stop`` is set."""
        stop = stop if stop is not None else threading.Event()
        if self.started_at is None:
            self.started_at = self.clock()
        start = self.clock()
        next_tick = start
        while not stop.is_set():
            now = self.clock()
            if duration is not None and now - start >= duration:
                break
            for change in self.step(now):
                if on_change is not None:
                    on_change(change)
            if on_problem is not None:
                for problem in self.new_problems():
                    on_problem(problem)
            next_tick += self.tick
            delay = next_tick - self.clock()
            if delay > 0:
                stop.wait(delay)
            else:
                next_tick = self.clock()

    def shutdown(self) -> None:
        """Shut every observer down (each once; errors are ignored)."""
        for observer in self.observers:
            try:
                observer.shutdown()
            except Exception:
                pass
        self.active = []

    def __enter__(self) -> Monitor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()
