"""Kernels of a plan: computeKernel of the seed's Section 4.4 (after Fikes, Hart and Nilsson 1972).

``K_{n+1} = G``; for ``i = n .. 1``: ``K_i = (K_{i+1} \\ eff(a_i)) ∪ pre(a_i)``, where
``K_{i+1} \\ eff(a_i)`` drops the literals whose atom the action's effect alters
(made true or made false).  ``K_i`` is what must hold before ``a_i`` for the
rest of the plan to reach the goal; the executor checks the kernels before each
action and skips ahead to the latest kernel that already holds (Fikes, Hart and
Nilsson 1981's action skipping), or replans when even ``K_i`` fails.

Each kernel keeps the literals of its successor first, in their order, then the
precondition's new literals in the action's order; a set of literals in the seed
(Table 4.1 lists the same literals in another order).
"""

from __future__ import annotations

from typing import AbstractSet, Iterable, Sequence

from mbd.robot.planning.strips import GroundAction, Literal, literals_hold

__all__ = ["compute_kernels", "latest_kernel"]


def compute_kernels(goal: Iterable[Literal], plan: Sequence[GroundAction]) -> list[tuple[Literal, ...]]:
    """The kernels ``[K_1, ..., K_{n+1}]`` of ``plan`` for ``goal``."""
    kernels: list[tuple[Literal, ...]] = [tuple(dict.fromkeys(goal))]
    for action in reversed(plan):
        altered = {lit.atom for lit in action.eff}
        kept = [lit for lit in kernels[-1] if lit.atom not in altered]
        kernels.append(tuple(dict.fromkeys(kept + list(action.pre))))
    kernels.reverse()
    return kernels


def latest_kernel(kernels: Sequence[Sequence[Literal]], state: AbstractSet[str], start: int = 0) -> int | None:
    """The largest index ``j >= start`` whose kernel holds in ``state`` (true atoms), or None."""
    for j in range(len(kernels) - 1, start - 1, -1):
        if literals_hold(kernels[j], state):
            return j
    return None
