"""Definition 8 with extra observations: is a fault set consistent, what does it predict.

A fault set ``F`` (component indices) is consistent with the observations when
``SD + OBS + {AB(c) | c in F} + {not AB(c) | c not in F}`` is satisfiable.  What
``F`` *predicts* for a Boolean atom ``a`` is the set of values ``a`` can take in
the models of that theory: :data:`TRUE` only, :data:`FALSE` only, or both
(:data:`BOTH`: the model leaves ``a`` open under ``F``).

Boolean theories are decided by one incremental SAT solver with assumptions;
theories with value components (adders, multipliers) through the engine's prover
(:func:`mbd.provers.select.make_prover`), one reset per extra observation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Sequence

from mbd.logic.theory import Theory
from mbd.provers.select import make_prover

if TYPE_CHECKING:
    from pysat.solvers import Solver

__all__ = ["Checker", "TRUE", "FALSE", "BOTH"]

TRUE = 1
FALSE = 2
BOTH = TRUE | FALSE


class Checker:
    """Consistency checks of fault sets against one observation set, with extra observations."""

    def __init__(self, theory: Theory) -> None:
        self.theory = theory
        self.checks = 0
        self._observations: dict[str, Any] = {}
        self._solver: Solver | None = None
        if not theory.values:  # python-sat only where a Boolean theory is checked (7 MB)
            from pysat.solvers import Solver

            from mbd.provers.sat import DEFAULT_SOLVER

            self._solver = Solver(name=DEFAULT_SOLVER, bootstrap_with=[list(c) for c in theory.clauses])
        self._base: list[int] = []

    def close(self) -> None:
        if self._solver is not None:
            self._solver.delete()
            self._solver = None

    def __enter__(self) -> Checker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_observations(self, observations: Mapping[str, Any]) -> None:
        """The observations every later check assumes (names already validated)."""
        self._observations = dict(observations)
        index = self.theory.index
        self._base = [
            index[n] if v else -index[n] for n, v in observations.items() if isinstance(v, bool) and n in index
        ]

    def _ab(self, faulty: frozenset[int]) -> list[int]:
        return [a if c in faulty else -a for c, a in enumerate(self.theory.ab)]

    def consistent(self, faulty: frozenset[int], extra: Mapping[str, bool] | None = None) -> bool:
        """Definition 8 for ``faulty`` under the observations plus ``extra``."""
        self.checks += 1
        if self._solver is not None:
            index = self.theory.index
            more = [index[n] if v else -index[n] for n, v in (extra or {}).items()]
            return bool(self._solver.solve(assumptions=self._base + self._ab(faulty) + more))
        prover = make_prover(self.theory)
        prover.reset({**self._observations, **(extra or {})})
        return prover.conflict(faulty) is None and prover.consistent_with_faults(faulty)

    def predictions(self, faulty: frozenset[int], atoms: Sequence[str]) -> list[int]:
        """Per atom, the values it can take under ``faulty``: TRUE, FALSE, BOTH (0: ``faulty``
        is inconsistent)."""
        solver = self._solver
        if solver is None:
            return [
                (TRUE if self.consistent(faulty, {a: True}) else 0)
                | (FALSE if self.consistent(faulty, {a: False}) else 0)
                for a in atoms
            ]
        self.checks += 1
        assumptions = self._base + self._ab(faulty)
        if not solver.solve(assumptions=assumptions):
            return [0] * len(atoms)
        index = self.theory.index
        columns = [index[name] for name in atoms]
        seen = [0] * len(atoms)

        def take(model: list[int]) -> None:
            for j, atom in enumerate(columns):
                seen[j] |= TRUE if atom <= len(model) and model[atom - 1] > 0 else FALSE

        take(solver.get_model() or [])
        for j, atom in enumerate(columns):
            if seen[j] == BOTH:
                continue  # an earlier model already showed both values
            self.checks += 1
            if solver.solve(assumptions=assumptions + [-atom if seen[j] == TRUE else atom]):
                take(solver.get_model() or [])
        return seen
