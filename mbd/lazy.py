"""Names a package re-exports, imported on first use (PEP 562 module ``__getattr__``).

``import mbd`` and ``import mbd.security`` stay cheap: a robot service that reads its
security settings, or ``mbd supervise`` before its first repair, does not import the
model reader, the provers, the search or networkx.  A package lists its public names
and the module each lives in::

    __getattr__, __dir__ = lazy_exports(__name__, {"Diagnoser": "mbd.search.diagnose"})

and keeps the same imports under ``if TYPE_CHECKING:`` for type checkers and readers.
"""

from __future__ import annotations

import sys
from importlib import import_module
from typing import Any, Callable, Mapping

__all__ = ["lazy_exports"]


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
