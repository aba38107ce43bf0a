"""SAT-based consistency checks (python-sat) for theories that are not Horn.

One incremental solver holds SD; observations and the normal assumptions are
passed as assumption literals, and the unsatisfiable core the solver returns
for the failed assumptions is the conflict (the components whose normal
literal is in it).
"""

from __future__ import annotations

from pysat.solvers import Solver

from mbd.logic.theory import Theory
from mbd.models.observations import Observations

__all__ = ["SatProver", "DEFAULT_SOLVER"]

DEFAULT_SOLVER = "glucose4"


class SatProver:
    """Consistency by SAT with assumptions and unsat cores."""

    name = "sat"

    def __init__(self, theory: Theory, solver: str = DEFAULT_SOLVER) -> None:
        self.theory = theory
        self.solver = Solver(name=solver, bootstrap_with=[list(c) for c in theory.clauses])
        self.normal_lits = [-a for a in theory.ab]
        self.component_of = {-a: i for i, a in enumerate(theory.ab)}
        self.obs_lits: list[int] = []
        self.checks = 0

    def close(self) -> None:
        self.solver.delete()

    def __enter__(self) -> SatProver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset(self, observations: Observations) -> None:
        index = self.theory.index
        self.obs_lits = [
            index[name] if value else -index[name]
            for name, value in observations.items()
            if isinstance(value, bool) and name in index
        ]

    def _core(self, assumptions: list[int]) -> frozenset[int] | None:
        self.checks += 1
        if self.solver.solve(assumptions=assumptions):
            return None
        core = self.solver.get_core() or []
        component_of = self.component_of
        return frozenset(component_of[lit] for lit in core if lit in component_of)

    def conflict(self, excluded: frozenset[int]) -> frozenset[int] | None:
        normal = self.normal_lits
        assumptions = self.obs_lits + [normal[c] for c in range(len(normal)) if c not in excluded]
        return self._core(assumptions)

    def consistent_with_faults(self, excluded: frozenset[int]) -> bool:
        normal = self.normal_lits
        assumptions = self.obs_lits + [normal[c] if c not in excluded else -normal[c] for c in range(len(normal))]
        self.checks += 1
        return bool(self.solver.solve(assumptions=assumptions))

    def conflict_of(self, normals: frozenset[int]) -> frozenset[int] | None:
        normal = self.normal_lits
        return self._core(self.obs_lits + [normal[c] for c in sorted(normals)])
