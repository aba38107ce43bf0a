"""Ranking a diagnosis result and choosing its next observation (the library's entry points).

:meth:`mbd.search.diagnose.Diagnoser.rank` and
:meth:`~mbd.search.diagnose.Diagnoser.next_observations` call these.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Sequence

from mbd.ranking.consistency import Checker
from mbd.ranking.entropy import Candidate, rank_observations
from mbd.ranking.observable import observable_atoms
from mbd.ranking.posterior import rank_diagnoses

if TYPE_CHECKING:
    from mbd.search.diagnose import Diagnoser, DiagnosisResult

__all__ = ["rank_result", "next_for_result", "MAX_RANKED"]

#: Results with more diagnoses than this are not ranked (each one is weighed).
MAX_RANKED = 20000


def _checker(diagnoser: "Diagnoser", observations: Mapping[str, Any]) -> Checker:
    checker: Checker | None = getattr(diagnoser, "_ranking_checker", None)
    if checker is None:
        checker = Checker(diagnoser.theory)
        diagnoser._ranking_checker = checker  # type: ignore[attr-defined]
    checker.set_observations(observations)
    return checker


def _sets(diagnoser: "Diagnoser", lists: Sequence[Sequence[str]]) -> list[frozenset[int]]:
    index = diagnoser.theory.component_index
    return [frozenset(index[n] for n in names) for names in lists]


def rank_result(diagnoser: "Diagnoser", result: "DiagnosisResult",
                observations: Mapping[str, Any], coverage: bool = True) -> "DiagnosisResult":
    """Rank ``result`` in place (and return it); a result without diagnoses is left as it is.

    ``coverage`` False: posteriors renormalised over the reported diagnoses, without
    weighing the other consistent fault sets (:func:`rank_diagnoses`)."""
    if result.probabilities is not None or result.size == 0 or result.size > MAX_RANKED:
        return result
    diagnoses = result.diagnoses
    theory = diagnoser.theory
    priors = [diagnoser.priors.get(name, 0.01) for name in theory.components]
    checker = _checker(diagnoser, observations)
    conflicts = _sets(diagnoser, result.conflicts)
    ranking = rank_diagnoses(checker, _sets(diagnoser, diagnoses), conflicts, priors, coverage=coverage)
    result.set_ranked([diagnoses[i] for i in ranking.order], ranking.probabilities, ranking)
    return result


def next_for_result(diagnoser: "Diagnoser", result: "DiagnosisResult", observations: Mapping[str, Any],
                    atoms: Sequence[str] | None = None) -> list[Candidate]:
    """The unobserved atoms (of ``atoms``, else the model's observable ones) by expected entropy.

    An unranked ``result`` is ranked first, without its coverage (the entropy needs
    only the posteriors renormalised over the reported diagnoses)."""
    rank_result(diagnoser, result, observations, coverage=False)
    if result.probabilities is None or result.ranking is None:
        return []
    if atoms is None:
        if diagnoser.model is not None:
            atoms = observable_atoms(diagnoser.model, diagnoser.theory)
        else:
            from mbd.ranking.observable import is_internal

            atoms = [a for a in diagnoser.theory.atoms[1:] if not is_internal(a)]
    index = diagnoser.theory.index
    candidates = [a for a in atoms if a not in observations and a in index and a not in diagnoser.theory.value_ports]
    checker = _checker(diagnoser, observations)
    return rank_observations(checker, _sets(diagnoser, result.diagnoses), result.ranking.normalized(), candidates)
