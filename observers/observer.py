"""The observer base class: configure, set up, evaluate at a given time, shut down.

An observer is the seed's Definition 13 (Section 6.3): a tuple ``(S, Omega)`` of a
specification ``S`` (the declaration's attributes) and the observation predicates
``Omega`` it yields (:attr:`Observer.atoms`).  Beyond the seed, every observation
is three-valued (true, false, unknown) and filtered by a start-up grace and a
debounce of ``k`` consecutive readings, because observers that fire during
start-up or flap are what users of ROS diagnostics and tug_observers complain
about most.

Lifecycle (the py_trees habit): ``__init__(declaration, model)`` only configures
and raises :class:`mbd.errors.ModelError` for a bad declaration;
``setup(session, clock)`` subscribes (:meth:`Observer.subscribe`: a Zenoh subscriber whose
callback notifies); ``evaluate(now)`` drains what the callbacks
enqueued (:meth:`Observer.notify`) and returns the current value of every atom;
``shutdown()`` releases.  Callbacks never evaluate: evaluation happens in the
owner's loop.
"""

from __future__ import annotations

import logging
import math
import re
from collections import deque
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping

from mbd.errors import MbdError
from mbd.models.attributes import Attributes
from mbd.models.model import Declaration, Model
from mbd.observers.json_payload import is_json_object, load_json

if TYPE_CHECKING:
    import zenoh

__all__ = [
    "INBOX_LIMIT",
    "Clock",
    "after",
    "Observer",
    "ValueFilter",
    "DEFAULT_GRACE_MS",
]

#: A monotonic clock: seconds as a float (``time.monotonic`` by default).
Clock = Callable[[], float]
#: Start-up grace when the declaration gives none.
DEFAULT_GRACE_MS = 1000.0
#: Events an observer's inbox holds; when the owner's loop falls this far behind, the
#: oldest are dropped (an observer reads the latest behaviour, not the whole past).
INBOX_LIMIT = 10_000
#: Seconds an observation stays unknown after a sample of its connection that cannot be read.
UNREADABLE_HOLD_S = 1.0
#: Largest sample read (bytes); a larger one cannot be read.
MAX_READ_BYTES = 1024 * 1024
_log = logging.getLogger("observers")

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*$")


def after(t: float) -> float:
    """The first float greater than ``t``: an observer that turns at ``now > t``
    wakes at ``after(t)``."""
    return math.nextafter(t, math.inf)


class ValueFilter:
    """Start-up grace and debounce of one atom's raw readings.

    ``update(raw, now)`` takes one reading and returns the reported value:
    a ``False`` reading before ``grace_until`` is no verdict (the reported value
    stays as it is); an unknown reading makes the reported value unknown at once;
    otherwise the reported value changes to ``raw`` after ``debounce``
    consecutive readings of ``raw``.
    """

    __slots__ = ("debounce", "grace_until", "reported", "_candidate", "_streak")

    def __init__(self, debounce: int = 1, grace_until: float = float("-inf")) -> None:
        self.debounce = debounce
        self.grace_until = grace_until
        self.reported: bool | None = None
        self._candidate: bool | None = None
        self._streak = 0

    @property
    def settling(self) -> bool:
        """A new value has been read but not yet ``debounce`` times in a row."""
        return self._streak > 0

    def update(self, raw: bool | None, now: float) -> bool | None:
        if raw is None:
            self.reported = None
            self._candidate = None
            self._streak = 0
            return None
        if raw is False and now < self.grace_until:
            return self.reported
        if raw is self.reported:
            self._candidate = None
            self._streak = 0
            return raw
        if raw is self._candidate:
            self._streak += 1
        else:
            self._candidate = raw
            self._streak = 1
        if self._streak >= self.debounce:
            self.reported = raw
            self._candidate = None
            self._streak = 0
        return self.reported


def unreadable_reason(payload: bytes | None) -> str | None:
    """Why a data sample cannot be read (not one JSON object within :data:`MAX_READ_BYTES`), or None.

    Every event of the stack's connections is one JSON object; a sample that is not one
    says nothing about the connection (neither produced nor correct)."""
    if payload is None:
        return None
    if len(payload) > MAX_READ_BYTES:
        return f"{len(payload)} bytes, over the limit of {MAX_READ_BYTES}"
    if is_json_object(payload):  # the common case, one call in C
        return None
    try:
        value = load_json(payload)
    except (ValueError, RecursionError) as problem:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        return f"not JSON: {str(problem)[:80]}"
    if not isinstance(value, dict):
        return f"a JSON {type(value).__name__}, not an object"
    return None


class Observer:
    """Base of every observer kind.

    Subclasses set :attr:`kind`, list their own attributes in :attr:`attributes`
    (the common ones, :attr:`COMMON_ATTRIBUTES`, are always allowed), configure
    themselves in ``__init__`` (calling ``super().__init__`` first), subscribe in
    :meth:`setup` (with :meth:`subscribe`), turn queued events into state in :meth:`on_event` and give the
    raw reading of every atom in :meth:`read`.
    """

    kind: ClassVar[str] = ""
    #: Attributes this kind accepts beyond :attr:`COMMON_ATTRIBUTES`.
    attributes: ClassVar[frozenset[str]] = frozenset()
    COMMON_ATTRIBUTES: ClassVar[frozenset[str]] = frozenset({"kind", "name", "atom", "grace-ms", "debounce"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        self.declaration = declaration
        self.model = model
        #: The declaration's attributes, read by the rules of :mod:`mbd.models.attributes`.
        self.settings = Attributes(
            "observer", declaration.attributes, declaration.location, what=f"<observer kind={self.kind!r}>"
        )
        self.settings.check_known(self.COMMON_ATTRIBUTES | self.attributes)
        self.grace_ms = self.number("grace-ms", DEFAULT_GRACE_MS, minimum=0.0)
        self.debounce = self.integer("debounce", 1, minimum=1)
        self.atoms: tuple[str, ...] = ()
        self.problems: list[str] = []
        #: Where a problem found while observing is also said (the monitor's problems).
        self.on_problem: Callable[[str], None] | None = None
        #: Every atom is unknown until this time: a sample that could not be read came (:meth:`unreadable`).
        self.unreadable_until = float("-inf")
        self.inbox: deque[tuple[float, str, Any]] = deque(maxlen=INBOX_LIMIT)
        self._clock: Clock | None = None
        self._filters: dict[str, ValueFilter] = {}
        self.started_at: float | None = None
        #: Evaluate again when the inbox holds events or the clock reaches this.
        self.wake_at = float("-inf")
        #: What the last :meth:`evaluate` returned.
        self.values: dict[str, bool | None] = {}

    # -- configuration helpers -------------------------------------------------

    @property
    def name(self) -> str:
        """The declared ``name``, else ``kind:atom``."""
        given = self.declaration.attributes.get("name")
        if given:
            return given
        return f"{self.kind}:{','.join(self.atoms)}" if self.atoms else self.kind

    def error(self, message: str) -> MbdError:
        """A :class:`ModelError` at this declaration's file and line."""
        return self.settings.error(message)

    def text(self, attribute: str, default: str | None = None) -> str:
        """An attribute's value; a missing attribute without default is an error."""
        return self.settings.text(attribute, default)

    def optional(self, attribute: str) -> str | None:
        """An attribute's stripped value, or None when absent or empty."""
        return self.settings.optional(attribute)

    def number(
        self,
        attribute: str,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
    ) -> float:
        """A numeric attribute (``None`` default: required)."""
        return self.settings.number(attribute, default, minimum, positive)

    def optional_number(self, attribute: str, positive: bool = False) -> float | None:
        """A numeric attribute that may be absent."""
        if self.optional(attribute) is None:
            return None
        return self.number(attribute, positive=positive)

    def integer(self, attribute: str, default: int | None = None, minimum: int | None = None) -> int:
        """A whole-number attribute (``None`` default: required)."""
        return self.settings.integer(attribute, default, minimum)

    def boolean(self, attribute: str, default: bool = False) -> bool:
        """A ``true``/``false`` attribute."""
        return self.settings.boolean(attribute, default)

    def choice(self, attribute: str, choices: tuple[str, ...]) -> str:
        """An attribute that takes one of ``choices`` (the first is the default)."""
        return self.settings.choice(attribute, choices)

    def connection_name(self, attribute: str = "connection") -> str:
        """A connection name the model declares (any name when there is no model)."""
        name = self.text(attribute)
        if not _NAME.match(name):
            raise self.error(f"{attribute}={name!r} is not a valid name")
        if self.model is not None and self.model.connections and name not in self.model.connections:
            if not self._model_mentions_connection(name):
                raise self.error(f"{attribute}={name!r} names no connection of the model")
        return name

    def _model_mentions_connection(self, name: str) -> bool:
        assert self.model is not None
        for component in self.model.components.values():
            for output in component.outputs:
                if output.connection == name or name in output.inputs:
                    return True
        return False

    def component_name(self, attribute: str = "component") -> str:
        """A component name the model declares (any name when there is no model)."""
        name = self.text(attribute)
        if not _NAME.match(name):
            raise self.error(f"{attribute}={name!r} is not a valid name")
        if self.model is not None and self.model.components and name not in self.model.components:
            raise self.error(f"{attribute}={name!r} names no component of the model")
        return name

    def connection_key(self, connection: str, attribute: str = "key") -> str:
        """The Zenoh key to watch: the ``key`` attribute, else the connection's key."""
        explicit = self.optional(attribute)
        if explicit is not None:
            return explicit
        if self.model is not None:
            declared = self.model.connections.get(connection)
            if declared is not None and declared.key:
                return declared.key
        raise self.error(
            f"connection {connection!r} has no Zenoh key: declare"
            f' <connection name={connection!r} key="..."/> or give {attribute}="..."'
        )

    def single_atom(self, default: str) -> tuple[str, ...]:
        """The ``atom`` attribute if given, else ``default``."""
        return (self.text("atom", default),)

    # -- lifecycle ---------------------------------------------------------------

    def setup(self, session: Any, clock: Clock) -> None:
        """Connect to the running system.  Subclasses call ``super().setup`` first."""
        self._clock = clock
        self.started_at = clock()
        grace_until = self.started_at + self.grace_ms / 1000.0
        self._filters = {atom: ValueFilter(self.debounce, grace_until) for atom in self.atoms}

    def notify(self, kind: str, payload: Any = None, at: float | None = None) -> None:
        """Enqueue an event (safe from any thread: this is all a callback does)."""
        if at is None:
            clock = self._clock
            at = clock() if clock is not None else 0.0
        self.inbox.append((at, kind, payload))

    def subscribe(
        self,
        session: Any,
        key: str,
        kind: str | Callable[[zenoh.Sample], str] = "sample",
        payload: Callable[[zenoh.Sample], Any] | None = None,
        *,
        liveliness: bool = False,
        **options: Any,
    ) -> Any:
        """Declare a subscriber on ``key`` whose callback notifies, and own it (:meth:`own`).

        Each sample becomes the event ``(clock(), kind, payload(sample))`` in the inbox, as
        :meth:`notify` enqueues it: ``kind`` a string or a function of the sample (a
        liveliness token's ``alive``/``gone``), ``payload`` None for no payload.
        ``liveliness`` declares on ``session.liveliness()``; ``options`` go to Zenoh
        (``history=True``).  The session may be the monitor's shared or pumped one
        (:mod:`mbd.observers.shared`, :mod:`mbd.observers.pumped`): the callback is the only
        per-sample work, one append.  Call it from :meth:`setup`, after ``super().setup``."""
        clock = self._clock
        if clock is None:
            raise RuntimeError(f"observer {self.name}: subscribe() before setup()")
        inbox = self.inbox
        callback: Callable[[zenoh.Sample], None]
        if callable(kind):
            kind_of = kind
            content = payload if payload is not None else (lambda sample: None)

            def callback(sample: zenoh.Sample) -> None:
                inbox.append((clock(), kind_of(sample), content(sample)))
        elif payload is not None:
            event, read = kind, payload

            def callback(sample: zenoh.Sample) -> None:
                inbox.append((clock(), event, read(sample)))
        else:
            fixed = kind

            def callback(sample: zenoh.Sample) -> None:
                inbox.append((clock(), fixed, None))

        where = session.liveliness() if liveliness else session
        return self.own(where.declare_subscriber(key, callback, **options))

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        """Take one queued event into the observer's state (owner's loop only)."""

    def take_events(self) -> None:
        """Take every queued event, oldest first, into the observer's state (:meth:`on_event`
        each; a kind whose events are many and simple takes them in one loop of its own)."""
        inbox = self.inbox
        while inbox:
            at, kind, payload = inbox.popleft()
            self.on_event(at, kind, payload)

    def say(self, message: str) -> None:
        """Report a problem found while observing (kept, logged, and passed to :attr:`on_problem`)."""
        self.problems.append(message)
        del self.problems[:-100]
        _log.warning("%s", message)
        if self.on_problem is not None:
            self.on_problem(message)

    def unreadable(self, at: float, key: str, reason: str) -> None:
        """A sample on ``key`` could not be read: every atom is unknown for :data:`UNREADABLE_HOLD_S`
        (neither the connection's production nor its value can be judged), said once per run of
        such samples."""
        if at >= self.unreadable_until:
            atoms = ", ".join(self.atoms)
            self.say(
                f"{self.name}: a sample on {key!r} cannot be read ({reason}): {atoms} unknown "
                f"until {UNREADABLE_HOLD_S:g} s after the last such sample"
            )
        self.unreadable_until = max(self.unreadable_until, at + UNREADABLE_HOLD_S)

    def reading(self, atom: str, value: bool | None, at: float) -> None:
        """Take one reading of ``atom`` now, from :meth:`on_event` (for kinds whose
        readings are events, such as ``value``: the debounce then counts samples)."""
        self._filters[atom].update(value, at)

    def read(self, now: float) -> Mapping[str, bool | None]:
        """The raw reading of every atom at ``now``, before grace and debounce.

        An atom left out of the mapping had no new reading (a kind that samples
        less often than it is evaluated, such as ``processes``): its reported
        value stays and its debounce count does not move.
        """
        raise NotImplementedError

    def evaluate(self, now: float) -> dict[str, bool | None]:
        """Drain the inbox, take one reading and return every atom's reported value."""
        filters = self._filters
        if not filters:  # evaluated without setup (pure tests): no grace
            self._filters = filters = {atom: ValueFilter(self.debounce) for atom in self.atoms}
        if self.inbox:
            self.take_events()
        raw = self.read(now)
        result: dict[str, bool | None] = {}
        wake = self.next_change(now)
        for atom, value_filter in filters.items():
            if atom in raw:
                result[atom] = value_filter.update(raw[atom], now)
            else:
                result[atom] = value_filter.reported
            if value_filter.settling:
                wake = now  # the next reading counts: evaluate at the next tick
            elif now < value_filter.grace_until < wake:
                wake = value_filter.grace_until
        if now < self.unreadable_until:  # a sample that cannot be read: nothing known for a while
            result = {atom: None for atom in result}
            wake = min(wake, after(self.unreadable_until))
        self.wake_at = wake
        self.values = result
        return result

    def next_change(self, now: float) -> float:
        """The earliest time after ``now`` at which :meth:`read` could read differently
        without a new event (``inf``: only an event can change it).

        The monitor evaluates an observer only when its inbox holds events or
        ``now >= wake_at``, so this must never be late; the default, ``-inf``,
        asks to be evaluated at every tick.
        """
        return float("-inf")

    def events_matter(self) -> bool:
        """Whether a queued event could change what :meth:`evaluate` reports before
        ``wake_at``; when not, the monitor leaves the events queued until then (the
        base: every event matters)."""
        return True

    def latency(self) -> float:
        """Seconds from a change in what the observer watches to the first raw reading
        that shows it, before debounce (the supervisor's adaptive stable window is built
        from these).  The base: read at every evaluation, so no latency of its own."""
        return 0.0

    def needs_session(self) -> bool:
        """Whether :meth:`setup` uses the Zenoh session (the base: yes).  A command whose
        observers need none opens none (``mbd observe`` of a stack that speaks no Zenoh)."""
        return True

    def own(self, declaration: Any) -> Any:
        """Keep a Zenoh declaration (subscriber, token, ...) for :meth:`shutdown` to undeclare."""
        self.__dict__.setdefault("_declarations", []).append(declaration)
        return declaration

    def shutdown(self) -> None:
        """Release what :meth:`setup` acquired.  Safe to call more than once.

        The base undeclares every declaration kept with :meth:`own`; a kind that
        acquires more calls ``super().shutdown()``.
        """
        declarations, self.__dict__["_declarations"] = self.__dict__.get("_declarations", []), []
        for declaration in declarations:
            try:
                declaration.undeclare()
            except Exception:  # the session may already be closed
                pass

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"
