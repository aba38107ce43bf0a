"""Is the system healthy?  Software observations by kind, and the one health verdict.

The compiler records which atoms are software observations
(:attr:`mbd.logic.theory.Theory.observation_kinds`): ``correct(e)`` of every
connection and ``correct_processes(x)`` of every SAM component (seed Section
6.2); hardware and environment predicates and circuit nets are the other
observations.  A system is healthy (seed Section 6.5: the supervisor acts only
when an observation fails) when no software observation is false and the
observations agree with the model, i.e. the empty set is a diagnosis.
"""

from __future__ import annotations

from typing import Mapping

from mbd.logic.theory import Theory
from mbd.search.diagnose import Diagnoser

__all__ = ["is_software_observation", "software_observations", "failed_software_observations", "healthy"]


def is_software_observation(theory: Theory, atom: str) -> bool:
    """True for ``correct(e)`` and ``correct_processes(x)`` atoms the model declares."""
    return atom in theory.observation_kinds


def software_observations(theory: Theory) -> frozenset[str]:
    """Every software observation atom of the theory."""
    return frozenset(theory.observation_kinds)


def failed_software_observations(theory: Theory, observations: Mapping[str, bool | None]) -> list[str]:
    """The software observations that are false, sorted."""
    kinds = theory.observation_kinds
    return sorted(atom for atom, value in observations.items() if value is False and atom in kinds)


def healthy(diagnoser: Diagnoser, observations: Mapping[str, bool | None]) -> bool:
    """No software observation is false and the known observations are consistent with the model.

    Unknown observations (None) and atoms the model does not have are left out.
    """
    theory = diagnoser.theory
    if failed_software_observations(theory, observations):
        return False
    diagnosis_atoms = {theory.atoms[a] for a in theory.ab_atoms()}
    known = {atom: value for atom, value in observations.items()
             if value is not None and atom in theory.index and atom not in diagnosis_atoms}
    return diagnoser.consistent(known, validated=True)
