"""Model names from what a system calls things.

Model names are ``[A-Za-z_][A-Za-z0-9_.-]*`` (docs/contracts.md section 1); keys and
ROS 2 names hold slashes, colons and more.  :func:`model_name` maps a path of chunks to
one name (chunks joined by ``.``, every other character ``_``), and :class:`NameBook`
keeps the names of one model unique.
"""

from __future__ import annotations

import re
from typing import Sequence

__all__ = ["model_name", "NameBook", "shortest_unique_suffixes"]

_BAD = re.compile(r"[^A-Za-z0-9_.-]")


def model_name(chunks: Sequence[str]) -> str:
    """``chunks`` (non-empty strings) as one valid model name."""
    text = ".".join(_BAD.sub("_", chunk) for chunk in chunks if chunk) or "_"
    return text if re.match(r"[A-Za-z_]", text) else f"_{text}"


def shortest_unique_suffixes(paths: Sequence[tuple[str, ...]]) -> list[tuple[str, ...]]:
    """For each path, its shortest suffix of chunks that no other path ends with
    (the whole path when none is shorter): ``a/x``, ``b/x``, ``c/y`` give
    ``a/x``, ``b/x``, ``y``."""
    result = []
    for i, path in enumerate(paths):
        others = [p for j, p in enumerate(paths) if j != i and p != path]
        for length in range(1, len(path) + 1):
            tail = path[-length:]
            if not any(o[-length:] == tail for o in others):
                result.append(tail)
                break
        else:
            result.append(path)
    return result


class NameBook:
    """The names given so far in one model: :meth:`give` returns ``wanted``, or
    ``wanted-2``, ``wanted-3``, ... when it is taken."""

    def __init__(self) -> None:
        self._taken: set[str] = set()

    def give(self, wanted: str) -> str:
        name, n = wanted, 1
        while name in self._taken:
            n += 1
            name = f"{wanted}-{n}"
        self._taken.add(name)
        return name
