"""One Zenoh subscriber per key expression, shared by the observers that watch it.

Several observers often watch one key (``MotionDelta`` is watched for its period and
for two values).  Each Zenoh subscriber with a Python callback costs a sample object
and a hand-over to a Python thread per sample, so the monitor
(:meth:`mbd.observers.monitor.Monitor.setup`) gives its observers a
:class:`SharedSubscriptions` session: one subscriber a key, each sample handed to
every observer of it.  It also counts what arrives (:attr:`SharedSubscriptions.arrivals`,
samples and liveliness tokens) and remembers every key expression it was asked for
(:attr:`SharedSubscriptions.tried`), so a command can say "connected, but nothing
arrived on these keys".
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    import zenoh

__all__ = ["SharedSubscriptions"]


class _Counter:
    """How many samples or tokens arrived through a :class:`SharedSubscriptions`."""

    __slots__ = ("count",)

    def __init__(self) -> None:
        self.count = 0


class _Share:
    """One Zenoh subscriber and the callbacks that share it."""

    def __init__(self, counter: _Counter) -> None:
        self.callbacks: tuple[Callable[[zenoh.Sample], None], ...] = ()
        self.subscriber: Any = None
        self.counter = counter

    def __call__(self, sample: zenoh.Sample) -> None:
        self.counter.count += 1
        for callback in self.callbacks:  # a tuple: replaced whole, read without a lock
            callback(sample)


class _ShareHandle:
    """What :meth:`SharedSubscriptions.declare_subscriber` returns: ``undeclare()`` leaves the share."""

    def __init__(self, owner: SharedSubscriptions, key: str, callback: Callable[[zenoh.Sample], None]) -> None:
        self._owner, self._key, self._callback = owner, key, callback

    def undeclare(self) -> None:
        self._owner._leave(self._key, self._callback)


class _Liveliness:
    """``session.liveliness()`` whose subscribers count the tokens they see."""

    def __init__(self, owner: SharedSubscriptions) -> None:
        self._owner = owner
        self._liveliness = owner._session.liveliness()

    def declare_subscriber(self, key: str, callback: Callable[[zenoh.Sample], None], **options: Any) -> Any:
        owner = self._owner
        owner._tried(f"{key} (liveliness)")
        counter = owner._counter

        def counted(sample: zenoh.Sample) -> None:
            counter.count += 1
            callback(sample)

        return self._liveliness.declare_subscriber(key, counted, **options)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._liveliness, name)


class SharedSubscriptions:
    """A session whose subscribers on one key expression share one Zenoh subscriber.

    Everything else (``get``, ...) is the wrapped session's; ``liveliness()``
    subscribers are counted in :attr:`arrivals` too.
    """

    def __init__(self, session: Any) -> None:
        self._session = session
        self._shares: dict[str, _Share] = {}
        self._lock = threading.Lock()
        self._counter = _Counter()
        self._keys: list[str] = []

    @property
    def arrivals(self) -> int:
        """Samples and liveliness tokens that arrived so far, on every key."""
        return self._counter.count

    @property
    def tried(self) -> list[str]:
        """Every key expression an observer subscribed to, in order (liveliness ones marked)."""
        return list(self._keys)

    def _tried(self, key: str) -> None:
        if key not in self._keys:
            self._keys.append(key)

    def liveliness(self) -> _Liveliness:
        return _Liveliness(self)

    def declare_subscriber(self, key: str, callback: Callable[[zenoh.Sample], None]) -> _ShareHandle:
        self._tried(key)
        with self._lock:
            share = self._shares.get(key)
            if share is None:
                share = _Share(self._counter)
                share.callbacks = (callback,)
                share.subscriber = self._session.declare_subscriber(key, share)
                self._shares[key] = share
            else:
                share.callbacks = (*share.callbacks, callback)
        return _ShareHandle(self, key, callback)

    def _leave(self, key: str, callback: Callable[[zenoh.Sample], None]) -> None:
        with self._lock:
            share = self._shares.get(key)
            if share is None or callback not in share.callbacks:
                return
            share.callbacks = tuple(c for c in share.callbacks if c is not callback)
            if share.callbacks:
                return
            del self._shares[key]
        try:
            share.subscriber.undeclare()
        except Exception:  # the session may be closed already
            pass

    @property
    def subscribed(self) -> list[str]:
        """The key expressions with a Zenoh subscriber now."""
        return list(self._shares)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._session, name)
