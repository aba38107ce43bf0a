"""Ranking a diagnosis result and choosing its next observation (the library's entry points).

:meth:`mbd.search.diagnose.Diagnoser.rank` and
:meth:`~mbd.search.diagnose.Diagnoser.next_observations` call these.
"""

from __future__ import annotations

import weakref
from typing import Any, Mapping, Protocol, Sequence, TypeVar

from mbd.logic.theory import Theory
from mbd.models.model import Model
from mbd.ranking.consistency import Checker
from mbd.ranking.entropy import Candidate, rank_observations
from mbd.ranking.observable import observable_atoms
from mbd.ranking.posterior import Ranking, rank_diagnoses

__all__ = ["rank_result", "next_for_result", "MAX_RANKED", "Diagnosing", "Ranked"]

#: Results with more diagnoses than this are not ranked (each one is weighed).
MAX_RANKED = 20000


class Diagnosing(Protocol):
    """What ranking reads of a diagnoser (:class:`mbd.search.diagnose.Diagnoser` is one)."""

    theory: Theory
    model: Model | None
    priors: dict[str, float]


class Ranked(Protocol):
    """What ranking reads and sets of a result (:class:`mbd.search.diagnose.DiagnosisResult` is one)."""

    conflicts: list[list[str]]
    probabilities: list[float] | None
    ranking: Ranking | None

    @property
    def size(self) -> int: ...

    @property
    def diagnoses(self) -> list[list[str]]: ...

    def set_ranked(self, diagnoses: list[list[str]], probabilities: list[float], ranking: Ranking) -> None: ...


R = TypeVar("R", bound=Ranked)

#: One consistency checker per diagnoser, made on its first ranking and dropped with it.
_CHECKERS: weakref.WeakKeyDictionary[Diagnosing, Checker] = weakref.WeakKeyDictionary()


def _checker(diagnoser: Diagnosing, observations: Mapping[str, Any]) -> Checker:
    checker = _CHECKERS.get(diagnoser)
    if checker is None:
        checker = _CHECKERS[diagnoser] = Checker(diagnoser.theory)
    checker.set_observations(observations)
    return checker


def _sets(diagnoser: Diagnosing, lists: Sequence[Sequence[str]]) -> list[frozenset[int]]:
    index = diagnoser.theory.component_index
    return [frozenset(index[n] for n in names) for names in lists]


def rank_result(diagnoser: Diagnosing, result: R, observations: Mapping[str, Any], coverage: bool = True) -> R:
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


def next_for_result(
    diagnoser: Diagnosing, result: Ranked, observations: Mapping[str, Any], atoms: Sequence[str] | None = None
) -> list[Candidate]:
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
