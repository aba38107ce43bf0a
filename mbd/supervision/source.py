"""Where the supervisor's observations come from: the :class:`ObservationSource` protocol.

The seed's monitoring loop (Section 6.3) checks every observer on a regular basis.
An observation source is that set of observers: ``step(now)`` evaluates them
(returning what changed, anything with ``atom`` and ``value``), ``known()`` the
observations that are not unknown, ``settle_times()`` how long each atom's
observers take at most to report a change (period, debounce, tick; the adaptive
stable window of :mod:`mbd.supervision.window` is built from them).
:class:`mbd.observers.monitor.Monitor` satisfies the protocol; ``mbd supervise`` finds
the factory of one through the entry-point group ``mbd.observation_sources``
(:func:`load_source_factory`), so mbd imports no observer.
"""

from __future__ import annotations

import inspect
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, Sequence, runtime_checkable

from mbd.entry_points import entry_points
from mbd.errors import UsageError
from mbd.models.model import Model

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.stack import StackIdentity

__all__ = [
    "ObservationSource",
    "WakingSource",
    "SourceFactory",
    "SOURCE_GROUP",
    "source_names",
    "load_source_factory",
    "open_source",
    "build_source",
]

#: The entry-point group of observation-source factories.
SOURCE_GROUP = "mbd.observation_sources"


@runtime_checkable
class ObservationSource(Protocol):
    """A set of observers evaluated together (seed Section 6.3)."""

    def step(self, now: float | None = None) -> Sequence[Any]:
        """Evaluate the observers at ``now``; the changes (each with ``atom`` and ``value``)."""
        ...

    def known(self) -> Mapping[str, bool]:
        """The current observations that are not unknown."""
        ...

    def settle_times(self) -> Mapping[str, float]:
        """Per atom, the seconds its observers take at most to report a change."""
        ...

    def shutdown(self) -> None:
        """Release what the observers hold."""
        ...


@runtime_checkable
class WakingSource(ObservationSource, Protocol):
    """A source that says when a change arrives (the observer agent's, whose observers run beside the
    data): the loop then sleeps until a change instead of ticking."""

    def wake_on_change(self, callback: Callable[[], None]) -> None:
        """Call ``callback`` (from any thread) each time a change arrives."""
        ...


#: ``factory(model, session, *, endpoint=None, tick=..., [stack=None, launcher=...]) -> ObservationSource``
#: (``stack``: the :class:`~mbd.repair.stack.StackIdentity` watched, ``launcher``: its launcher's prefix;
#: a factory that does not take them is called without).
SourceFactory = Callable[..., ObservationSource]


def source_names() -> list[str]:
    """The names of the installed observation-source factories."""
    return sorted({e.name for e in entry_points(group=SOURCE_GROUP)})


def load_source_factory(name: str) -> SourceFactory:
    """The factory registered as ``name``; UsageError naming the installed ones otherwise."""
    found = [e for e in entry_points(group=SOURCE_GROUP) if e.name == name]
    if not found:
        known = ", ".join(source_names()) or "none installed"
        raise UsageError(f"no observation source {name!r} (known: {known})")
    try:
        factory: SourceFactory = found[0].load()
    except Exception as problem:
        raise UsageError(f"observation source {name!r} failed to load: {type(problem).__name__}: {problem}") from None
    return factory


def build_source(
    factory: SourceFactory,
    model: Model,
    session: Any,
    *,
    endpoint: str | None,
    tick: float,
    stack: StackIdentity | None = None,
    launcher: str = "robot/launcher",
) -> ObservationSource:
    """``factory``'s source, told the stack watched when it takes ``stack`` and ``launcher``."""
    extra: dict[str, Any] = {}
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        parameters = {}  # type: ignore[assignment]
    takes_all = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    if stack is not None and (takes_all or "stack" in parameters):
        extra["stack"] = stack
        if takes_all or "launcher" in parameters:
            extra["launcher"] = launcher
    return factory(model, session, endpoint=endpoint, tick=tick, **extra)


def open_source(
    name: str, model: Model, session: Any, *, endpoint: str | None, tick: float, stack: StackIdentity | None = None
) -> ObservationSource:
    """Build and set up the source ``name`` for ``model`` on ``session`` (watching ``stack``)."""
    return build_source(load_source_factory(name), model, session, endpoint=endpoint, tick=tick, stack=stack)
