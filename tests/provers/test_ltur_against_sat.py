"""LTUR (incremental) against python-sat on random Horn theories.

A random Horn theory over a few atoms with some components' normal atoms in
bodies and heads, random observations, then a random walk of excluded sets as
HS-DAG makes them: after every move the incremental state must answer exactly
what a fresh SAT call answers, and every conflict it returns must be one.
"""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st
from pysat.solvers import Minisat22

from mbd.logic.theory import Theory
from mbd.provers.ltur import LturProver
from tests.budget import examples


def random_horn(rng: random.Random) -> tuple[Theory, dict[str, bool]]:
    theory = Theory(name="random-horn")
    for i in range(rng.randint(1, 8)):
        theory.add_component(f"c{i}")
    plain = [theory.atom(f"p{i}") for i in range(rng.randint(1, 10))]
    normals = [-a for a in theory.ab]  # the normal literal, "positive" after renaming
    for _ in range(rng.randint(1, 25)):
        body = rng.sample(plain, rng.randint(0, min(3, len(plain))))
        lits = [-b for b in body]
        if rng.random() < 0.6:
            lits += [-n for n in rng.sample(normals, rng.randint(1, min(2, len(normals))))]
        r = rng.random()
        if r < 0.6:
            lits.append(rng.choice(plain))
        elif r < 0.7:
            lits.append(rng.choice(normals))  # a rule concluding normality (SAM step 4)
        theory.add_clause(lits)
    observations = {theory.atoms[a]: rng.random() < 0.5 for a in plain if rng.random() < 0.4}
    return theory, observations


def sat(theory: Theory, units: list[int]) -> bool:
    with Minisat22(bootstrap_with=[list(c) for c in theory.clauses]) as solver:
        return bool(solver.solve(assumptions=units))


@settings(max_examples=examples(300), deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_incremental_ltur_agrees_with_sat_on_random_walks(seed: int) -> None:
    rng = random.Random(seed)
    theory, observations = random_horn(rng)
    assert theory.is_horn()
    obs = [theory.index[k] if v else -theory.index[k] for k, v in observations.items()]
    prover = LturProver(theory)
    prover.reset(observations)
    n = len(theory.components)
    excluded: frozenset[int] = frozenset()
    for _ in range(12):
        if excluded and rng.random() < 0.4:
            excluded = excluded - {rng.choice(sorted(excluded))}
        else:
            excluded = excluded | {rng.randrange(n)}
        normal = [-theory.ab[c] for c in range(n) if c not in excluded]
        conflict = prover.conflict(excluded)
        assert (conflict is None) == sat(theory, obs + normal)
        if conflict is not None:
            assert not (conflict & excluded)
            assert not sat(theory, obs + [-theory.ab[c] for c in conflict])
        else:
            faults = [theory.ab[c] for c in excluded]
            assert prover.consistent_with_faults(excluded) == sat(theory, obs + normal + faults)
        subset = frozenset(c for c in range(n) if rng.random() < 0.5)
        found = prover.conflict_of(subset)
        assert (found is None) == sat(theory, obs + [-theory.ab[c] for c in subset])
        if found is not None:
            assert found <= subset
            assert not sat(theory, obs + [-theory.ab[c] for c in found])


@settings(max_examples=examples(300), deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_ltur_follows_changing_observations_exactly_like_a_fresh_reset(seed: int) -> None:
    """Observation sets that change a little at a time (a supervisor's snapshots): the
    incrementally updated states must be the least models a fresh reset builds."""
    rng = random.Random(seed)
    theory, observations = random_horn(rng)
    plain = [theory.atoms[a] for a in range(1, theory.num_atoms + 1) if theory.atoms[a].startswith("p")]
    n = len(theory.components)
    prover = LturProver(theory)
    prover.reset(observations)
    for _ in range(8):
        for _ in range(rng.randint(1, 2)):
            name = rng.choice(plain)
            if name in observations and rng.random() < 0.4:
                del observations[name]
            else:
                observations[name] = rng.random() < 0.5
        prover.reset(observations)
        fresh = LturProver(theory)
        fresh.reset(observations)
        # equal least models; where SD and OBS are inconsistent by themselves, which
        # atoms hold past the contradiction depends on where propagation was cut
        exact = not fresh.base.inconsistent()
        if exact:
            assert bytes(prover.base.true) == bytes(fresh.base.true)
        obs = [theory.index[k] if v else -theory.index[k] for k, v in observations.items()]
        for _ in range(3):
            excluded = frozenset(c for c in range(n) if rng.random() < 0.3)
            conflict = prover.conflict(excluded)
            fresh.conflict(excluded)
            if exact:
                assert bytes(prover.state.true) == bytes(fresh.state.true)
            normal = [-theory.ab[c] for c in range(n) if c not in excluded]
            assert (conflict is None) == sat(theory, obs + normal)
            if conflict is not None:
                assert not sat(theory, obs + [-theory.ab[c] for c in conflict])
            subset = frozenset(c for c in range(n) if rng.random() < 0.5)
            found = prover.conflict_of(subset)
            assert (found is None) == sat(theory, obs + [-theory.ab[c] for c in subset])
