"""Names a package re-exports, imported on first use (PEP 562 module ``__getattr__``).

``import mbd`` and ``import mbd.security`` stay cheap: a robot service that reads its
security settings, or ``mbd supervise`` before its first repair, does not import the
model reader, the provers, the search or networkx.  A package lists its public names
and the module each lives in::

    __getattr__, __dir__ = lazy_exports(__name__, {"Diagnoser": "mbd.search.diagnose"})

and keeps the same imports under ``if TYPE_CHECKING:`` for type checkers and readers.

:func:`lazy_logger` is the same for :mod:`logging`: a module of a long-running process
that logs only on rare failures (the observer agent's lost publication) names its logger
at import and imports :mod:`logging` (about 0.6 MB of a supervisor's resident memory) on
its first message.
"""

from __future__ import annotations

import sys
from importlib import import_module
from typing import TYPE_CHECKING, Any, Callable, Mapping, cast

if TYPE_CHECKING:
    import logging

__all__ = ["LazyLogger", "lazy_exports", "lazy_logger"]


def lazy_exports(package: str, names: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` for ``names`` (name -> module)."""

    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip this function
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


class LazyLogger:
    """``logging.getLogger(name)``, got on the first use of any of its attributes."""

    __slots__ = ("_name", "_logger")

    def __init__(self, name: str) -> None:
        self._name = name
        self._logger: logging.Logger | None = None

    @property
    def logger(self) -> logging.Logger:
        """The real logger (imports :mod:`logging` the first time)."""
        if self._logger is None:
            import logging

            self._logger = logging.getLogger(self._name)
        return self._logger

    def __getattr__(self, attribute: str) -> Any:
        return getattr(self.logger, attribute)

    def __repr__(self) -> str:
        return f"<LazyLogger {self._name}>"


def lazy_logger(name: str) -> logging.Logger:
    """A stand-in for ``logging.getLogger(name)`` that imports :mod:`logging` on first use.

    Typed as the logger it stands for: every call (``info``, ``warning``, ``isEnabledFor``,
    ``handlers``...) goes to the real one.
    """
    return cast("logging.Logger", LazyLogger(name))
