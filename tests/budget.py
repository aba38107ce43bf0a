"""How thorough this test run is: the fast loop samples, the full suite is exhaustive.

``python -m pytest -m "not live"`` is the fast loop (tests/conftest.py sets ``MBD_TESTS=fast``
for it, unless ``MBD_TESTS`` is set already): property tests draw fewer examples
(:func:`examples`), scenario catalogs are sampled (:func:`sample`) and tests marked ``slow``
(exhaustive checks over whole catalogs, large inputs) are left out.  Every other run, the full suite and
CI's, draws every example and checks every scenario.  ``MBD_TESTS=full python -m pytest -m
"not live"`` is the fast subset at full thoroughness.
"""

from __future__ import annotations

import os
from typing import Sequence, TypeVar

__all__ = ["FAST", "examples", "sample"]

T = TypeVar("T")

#: True in the fast loop.
FAST = os.environ.get("MBD_TESTS", "full") == "fast"

#: The share of a property test's examples the fast loop draws, and its floor.
FAST_SHARE = 0.1
FAST_FLOOR = 10


def examples(full: int) -> int:
    """``max_examples`` for a property test that draws ``full`` examples in the full suite."""
    return min(full, max(FAST_FLOOR, round(full * FAST_SHARE))) if FAST else full


def sample(items: Sequence[T], keep: int) -> list[T]:
    """``items`` in the full suite; in the fast loop, ``keep`` of them spread evenly over the
    sequence (the first and the last among them), so every region of a catalog is still checked."""
    items = list(items)
    if not FAST or len(items) <= keep:
        return items
    if keep <= 1:
        return items[:1]
    step = (len(items) - 1) / (keep - 1)
    return [items[round(i * step)] for i in range(keep)]
