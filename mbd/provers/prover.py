"""The consistency checks a hitting-set search asks of a prover.

Components are indices into ``theory.components``.  For a set ``excluded`` of
components, ``conflict(excluded)`` decides SD + OBS + {not AB(c) | c not in
excluded}: None when consistent, else a conflict (Definition 9: a set of
components whose normality together with SD and OBS is inconsistent), which
need not be minimal.  :func:`minimize_conflict` makes it minimal.
"""

from __future__ import annotations

from typing import Protocol

from mbd.logic.theory import Theory
from mbd.models.observations import Observations

__all__ = ["Prover", "minimize_conflict"]


class Prover(Protocol):
    """A consistency checker bound to one theory; observations are set per diagnosis."""

    name: str
    theory: Theory

    def reset(self, observations: Observations) -> None:
        """Take a new observation set (all components assumed normal)."""
        ...

    def conflict(self, excluded: frozenset[int]) -> frozenset[int] | None:
        """A conflict among the components not in ``excluded``, or None if consistent."""
        ...

    def consistent_with_faults(self, excluded: frozenset[int]) -> bool:
        """Definition 8 for D = ``excluded``: SD + OBS + AB(D) + not AB(rest) consistent.

        Called after :meth:`conflict` returned None for the same set.
        """
        ...

    def conflict_of(self, normals: frozenset[int]) -> frozenset[int] | None:
        """A conflict within ``normals`` (only those assumed normal), or None."""
        ...


def minimize_conflict(prover: Prover, conflict: frozenset[int]) -> frozenset[int]:
    """A minimal conflict inside ``conflict`` by deletion (each test may shrink it further).

    Deletion-based minimisation (the linear variant of Junker's QuickXplain
    family): drop one element; if what is left is still a conflict, keep the
    (possibly smaller) conflict the prover returns for it.
    """
    current = conflict
    for element in sorted(conflict):
        if element not in current:
            continue
        smaller = prover.conflict_of(current - {element})
        if smaller is not None:
            current = smaller
    return current
