"""Optional dependencies (the extras of ``pip install 'mbd[...]'``) and the one line a command
says when the one it needs is missing.

============  ==========================================  ==================================
extra         what needs it                               brings
============  ==========================================  ==================================
``plot``      ``mbd timeline -o run.png``, ``--timeline``  matplotlib
``web``       the live view (``mbd supervise --http``)     aiohttp
``docs``      building the documentation site             MkDocs, Material, mkdocstrings
============  ==========================================  ==================================
"""

from __future__ import annotations

import importlib
from types import ModuleType

from mbd.errors import UsageError

__all__ = ["require", "MissingExtra", "missing_extra_message"]


class MissingExtra(UsageError):
    """A command needs an optional dependency that is not installed (exit 2, one line)."""


def missing_extra_message(what: str, extra: str, module: str) -> str:
    """``<what> needs the <extra> extra (<module> is not installed): pip install 'mbd[<extra>]'``."""
    return f"{what} needs the {extra} extra ({module} is not installed): pip install 'mbd[{extra}]'"


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module``, or raise :class:`MissingExtra` naming the ``extra`` that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(missing_extra_message(what, extra, module)) from None
