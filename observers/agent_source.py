"""The supervisor's side of an observer agent: the changes it publishes as an observation source.

:class:`AgentSource` satisfies :class:`mbd.supervision.source.ObservationSource`: it
attaches to an :class:`~mbd.observers.agent.ObserverAgent` (asks ``<prefix>/state``),
subscribes to ``<prefix>/changes`` and, at each :meth:`AgentSource.step`, returns
the changes that arrived, in the agent's order.  Only changes and a heartbeat a
second reach the supervisor, instead of every sample its observers watch.

What can go wrong is seen and told: a message missed (a gap in ``seq``) or an agent
that restarted (another ``agent`` id) makes the source ask for the whole state again;
an agent silent for ``silence`` seconds makes every atom unknown (no verdict on what
nobody observes) until it answers again.  :class:`AgentView` is that bookkeeping
without Zenoh (tests feed it messages).
"""

from __future__ import annotations

import collections
import json
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from mbd.lazy import lazy_logger
from mbd.models.model import Model
from mbd.observers.agent import changes_key, observers_fingerprint, state_key

Clock = Callable[[], float]

__all__ = ["AgentView", "AgentSource", "AgentUnavailable", "Change", "attach_agent", "ASK_AGAIN"]

_log = lazy_logger(__name__)  # logging is imported on the first message

#: Seconds after which a state asked for and not answered is asked for again (the question
#: may have been lost with the link: a hub stalled or restarted).
ASK_AGAIN = 1.0


@dataclass(frozen=True)
class Change:
    """An observation changed, as the agent reported it: ``at`` seconds after its monitor was set up.

    The fields of :class:`mbd.observers.monitor.Change`; defined here so that a supervisor
    attached to an agent never imports the observers themselves.
    """

    at: float
    atom: str
    value: bool | None

    def as_json(self) -> dict[str, Any]:
        return {"at": round(self.at, 3), "atom": self.atom, "value": self.value}


class AgentUnavailable(Exception):
    """No agent answered, or it observes other observers than the model declares."""


class AgentView:
    """The observations an agent reported: values in its atoms' order, kept in sequence."""

    def __init__(self, fingerprint: str) -> None:
        self.fingerprint = fingerprint
        self.values: dict[str, bool | None] = {}
        self.settle: dict[str, float] = {}
        self.agent = ""
        self.seq = -1
        self.problems: list[str] = []

    def apply_state(self, state: Mapping[str, Any]) -> list[Change]:
        """Take a state message; the changes from what was held (AgentUnavailable on a mismatch)."""
        if state.get("fingerprint") != self.fingerprint:
            raise AgentUnavailable("the agent observes other observers than this model declares")
        atoms = [str(a) for a in state["atoms"]]
        values = [None if v is None else bool(v) for v in state["values"]]
        if len(atoms) != len(values):
            raise AgentUnavailable("the agent's state is malformed")
        if self.values and list(self.values) != atoms:
            raise AgentUnavailable("the agent's atoms changed")
        at = float(state.get("at", 0.0))
        changes = []
        for atom, value in zip(atoms, values):
            if self.values.get(atom) is not value:  # a first state: every known atom is news
                changes.append(Change(at, atom, value))
            self.values[atom] = value
        self.settle = {str(a): float(s) for a, s in dict(state.get("settle", {})).items()}
        self.agent = str(state["agent"])
        self.seq = int(state["seq"])
        self.problems.extend(str(p) for p in state.get("problems", ()))
        return changes

    def apply(self, message: Mapping[str, Any]) -> list[Change] | None:
        """Take one changes message; None when it is out of sequence (ask for the state again)."""
        if str(message.get("agent")) != self.agent:
            return None
        seq = int(message["seq"])
        if seq <= self.seq:
            return []  # already in the state that was answered
        if seq != self.seq + 1:
            return None
        self.seq = seq
        changes = []
        for at, atom, value in message.get("changes", ()):
            if atom in self.values and self.values[atom] is not value:
                self.values[atom] = None if value is None else bool(value)
                changes.append(Change(float(at), str(atom), self.values[atom]))
        self.problems.extend(str(p) for p in message.get("problems", ()))
        return changes

    def forget(self, at: float) -> list[Change]:
        """Every atom unknown (the agent went silent); the changes."""
        changes = [Change(at, a, None) for a, v in self.values.items() if v is not None]
        for atom in self.values:
            self.values[atom] = None
        self.agent, self.seq = "", -1
        return changes


class AgentSource:
    """The observations of the agent under ``prefix``, as an observation source.

    Raises :class:`AgentUnavailable` when no agent answers within ``timeout`` seconds
    or it runs other observers than ``model`` declares (compared by
    :func:`~mbd.observers.agent.observers_fingerprint`).
    """

    def __init__(
        self,
        model: Model,
        session: Any,
        *,
        prefix: str,
        tick: float,
        clock: Clock = time.monotonic,
        timeout: float = 5.0,
        silence: float = 3.0,
    ) -> None:
        self.model = model
        self.session = session
        self.prefix = prefix.rstrip("/")
        self.tick = tick
        self.clock = clock
        self.timeout = timeout
        self.silence = silence
        self.view = AgentView(observers_fingerprint(model))
        self._inbox: collections.deque[tuple[str, bytes]] = collections.deque(maxlen=10_000)
        self._pending_state = False
        self._asked_at = float("-inf")
        self._reported = 0
        inbox = self._inbox
        self._wake: Any = None

        def on_changes(sample: Any) -> None:
            inbox.append(("changes", sample.payload.to_bytes()))
            wake = self._wake
            if wake is not None:
                wake()

        self._subscriber = session.declare_subscriber(changes_key(self.prefix), on_changes)
        try:
            state = self._ask_blocking()
            #: What the first state said: handed out by the first :meth:`step`.
            self._first: list[Change] = self.view.apply_state(state)
        except BaseException:
            self.shutdown()
            raise
        self._heard_at = clock()

    # -- talking to the agent ----------------------------------------------------
    def _ask_blocking(self) -> dict[str, Any]:
        """The agent's state, asked again until ``timeout`` (a new session may not know the
        agent's queryable yet: it then gets no reply at once)."""
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            try:
                for reply in self.session.get(state_key(self.prefix), timeout=max(0.1, min(1.0, left))):
                    ok = getattr(reply, "ok", None)
                    if ok is not None:
                        answer: dict[str, Any] = json.loads(ok.payload.to_bytes())
                        return answer
            except Exception as problem:
                raise AgentUnavailable(f"the observer agent did not answer: {problem}") from None
            if time.monotonic() + 0.1 >= deadline:
                raise AgentUnavailable(f"no observer agent answers on {state_key(self.prefix)}")
            time.sleep(0.1)

    def _ask(self, now: float) -> None:
        """Ask for the state again without waiting (the answer comes through the inbox)."""
        if self._pending_state and now - self._asked_at < min(self.timeout, ASK_AGAIN):
            return
        self._pending_state, self._asked_at = True, now
        inbox = self._inbox

        def on_reply(reply: Any) -> None:
            ok = getattr(reply, "ok", None)
            if ok is not None:
                inbox.append(("state", ok.payload.to_bytes()))
                wake = self._wake
                if wake is not None:
                    wake()

        try:
            self.session.get(state_key(self.prefix), on_reply, timeout=self.timeout)
        except Exception as problem:
            _log.info("observer agent: asking for the state failed: %s", problem)

    # -- the observation source --------------------------------------------------
    def step(self, now: float | None = None) -> Sequence[Change]:
        if now is None:
            now = self.clock()
        changes, self._first = self._first, []
        inbox, view = self._inbox, self.view
        while inbox:
            kind, payload = inbox.popleft()
            try:
                message = json.loads(payload)
            except ValueError:
                continue
            self._heard_at = now
            if kind == "state":
                self._pending_state = False
                try:
                    changes.extend(view.apply_state(message))
                except (AgentUnavailable, KeyError, TypeError, ValueError) as problem:
                    view.problems.append(f"observer agent: {problem}")
                continue
            if self._pending_state:
                continue  # the state asked for is the next picture
            try:
                applied = view.apply(message)
            except (KeyError, TypeError, ValueError):
                applied = None
            if applied is None:
                self._ask(now)
            else:
                changes.extend(applied)
        if now - self._heard_at > self.silence:
            lost = view.forget(now)
            if lost:
                view.problems.append(f"observer agent silent for {self.silence:g} s: observations unknown")
            changes.extend(lost)
            self._ask(now)
        elif self._pending_state:  # no answer yet: the question may be lost, ask again in time
            self._ask(now)
        return changes

    def wake_on_change(self, callback: Any) -> None:
        """Call ``callback()`` (from Zenoh's thread) whenever a message arrives: the owner's
        loop need not tick to see a change early."""
        self._wake = callback
        if self._first:
            callback()

    @property
    def values(self) -> dict[str, bool | None]:
        return self.view.values

    @property
    def atoms(self) -> list[str]:
        return list(self.view.values)

    def known(self) -> Mapping[str, bool]:
        return {atom: value for atom, value in self.view.values.items() if value is not None}

    def settle_times(self) -> Mapping[str, float]:
        """The agent's settle times plus one tick of this source's owner (the change waits for it)."""
        return {atom: seconds + self.tick for atom, seconds in self.view.settle.items()}

    def new_problems(self) -> list[str]:
        fresh = self.view.problems[self._reported :]
        self._reported = len(self.view.problems)
        return fresh

    def shutdown(self) -> None:
        subscriber, self._subscriber = getattr(self, "_subscriber", None), None
        if subscriber is not None:
            try:
                subscriber.undeclare()
            except Exception:
                pass


def attach_agent(model: Model, session: Any, *, prefix: str, tick: float, timeout: float = 5.0) -> AgentSource | None:
    """An :class:`AgentSource` when an agent of ``model``'s observers answers under ``prefix``, else None."""
    if session is None:
        return None
    try:
        return AgentSource(model, session, prefix=prefix, tick=tick, timeout=timeout)
    except AgentUnavailable as why:
        _log.info("%s: observing in this process", why)
        return None
