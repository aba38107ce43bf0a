"""What every diagnosis engine offers, and the result it returns.

An engine is built once per compiled theory (a supervisor or the DXC harness
compiles a system once) and then diagnoses many observation sets.  Engines are
registered by name in :mod:`mbd.search.diagnose` (``hs-dag``, ``maxsat``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Mapping, Protocol

from mbd.logic.groups import Group
from mbd.logic.theory import Theory

if TYPE_CHECKING:
    from fractions import Fraction

__all__ = ["Observations", "EngineResult", "Engine"]

#: Observations by atom name: booleans for propositional atoms, numbers for value ports.
Observations = Mapping[str, "bool | Fraction"]


@dataclass
class EngineResult:
    """Diagnoses and conflicts as sets of component indices of the theory.

    ``group`` holds the minimal diagnoses (Definition 8) in compact form
    (:class:`mbd.logic.groups.Group`), ``conflicts`` the minimal conflicts
    (Definition 9) the search found or used.  ``complete`` is False when a
    limit (time, cardinality, node count) stopped the search before it could
    prove it found every diagnosis it was asked for.  ``diagnoses`` expands the
    group on first use, sorted by size and then by component index.
    """

    group: Group
    conflicts: list[frozenset[int]] = field(default_factory=list)
    complete: bool = True
    engine: str = ""
    stats: dict[str, float | int] = field(default_factory=dict)
    _expanded: list[frozenset[int]] | None = field(default=None, init=False, repr=False, compare=False)

    @staticmethod
    def of(diagnoses: Iterable[Iterable[int]], **fields: object) -> EngineResult:
        """A result from explicit diagnoses (put in compact form)."""
        return EngineResult(Group.of(diagnoses), **fields)  # type: ignore[arg-type]

    @property
    def diagnoses(self) -> list[frozenset[int]]:
        """Every diagnosis, sorted by size and then by component index (expanded once)."""
        if self._expanded is None:
            self._expanded = self.group.sorted_sets()
        return self._expanded


class Engine(Protocol):
    """A diagnosis engine bound to one compiled theory."""

    name: str

    def __init__(self, theory: Theory) -> None: ...

    def diagnose(
        self,
        observations: Observations,
        *,
        all_minimal: bool = False,
        max_card: int | None = None,
        deadline: float | None = None,
    ) -> EngineResult:
        """Diagnose one observation set.

        Default: every minimum-cardinality diagnosis.  ``all_minimal``: every
        subset-minimal diagnosis (up to ``max_card`` components if given).
        ``deadline`` is a ``time.perf_counter()`` value after which the engine
        returns what it has with ``complete=False``.  Observation names are
        already validated against the theory.
        """
        ...
