"""The diagnosis front-end: one :class:`Diagnoser` per compiled model, many diagnoses.

Engines by name (the default is chosen per model, in the spirit of networkx's
``default_flow_func``):

- ``hs-dag``: Reiter's hitting-set DAG (:mod:`mbd.search.hs_dag`) over LTUR for Horn
  theories, SAT otherwise, plus value propagation;
- ``maxsat``: minimum-cardinality search by MaxSAT (:mod:`mbd.search.maxsat`) for large
  circuits that are not Horn;
- ``auto``: ``hs-dag`` for Horn theories, theories with value components and small
  theories; ``maxsat`` for gate-level circuits of any size (its fault simulation
  settles most circuit scenarios without search) and for other non-Horn theories
  with more than :data:`MAXSAT_MIN_COMPONENTS` components.
"""

from __future__ import annotations

import itertools
import time
from typing import Any, Iterator, Mapping, Sequence

from mbd.circuits.netlist import circuit_of
from mbd.errors import UsageError
from mbd.logic.groups import Group
from mbd.logic.theory import Theory
from mbd.models.compiler import compile_model
from mbd.models.model import Model
from mbd.models.observations import Observations, validate_observations
from mbd.ranking.posterior import Ranking
from mbd.ranking.priors import SOFTWARE_PRIOR, priors_of
from mbd.search.engine import Engine, EngineResult
from mbd.search.hs_dag import HsDagEngine

__all__ = ["Diagnoser", "DiagnosisResult", "diagnose", "ENGINES", "MAXSAT_MIN_COMPONENTS"]

ENGINES = ("auto", "hs-dag", "maxsat")
MAXSAT_MIN_COMPONENTS = 40


class DiagnosisResult:
    """The answer of one diagnosis, in component names (docs/contracts.md section 4).

    The diagnoses are held as a compact group (:class:`mbd.logic.groups.Group`:
    a disjoint union of products of interchangeable components) and expanded
    only on demand:

    - ``size``: the exact number of diagnoses;
    - ``groups``: the products, each a list of choices (sorted lists of names);
      its diagnoses are the sets made of one name from each choice;
    - ``diagnoses``: every diagnosis, sorted by size and then by names (the
      contract's order), expanded and sorted once, on first use;
    - ``iter_diagnoses()``: every diagnosis in the groups' order, without
      sorting, for paging through a large group;
    - ``expand(limit)``: at most ``limit`` diagnoses, in the contract's order
      when they are all of them, else the first ``limit`` in the groups' order.
    """

    def __init__(
        self,
        model: str,
        consistent: bool,
        group: Group,
        names: Sequence[str],
        rank: Sequence[int],
        conflicts: list[list[str]],
        complete: bool,
        engine: str,
        stats: dict[str, float | int],
    ) -> None:
        self.model = model
        self.consistent = consistent
        self.conflicts = conflicts
        self.complete = complete
        self.engine = engine
        self.stats = stats
        self._group = group
        self._names = names
        self._rank = rank
        self._expanded: list[list[str]] | None = None
        #: Posteriors aligned with ``diagnoses`` once ranked (:meth:`Diagnoser.rank`), else None.
        self.probabilities: list[float] | None = None
        #: The ranking's coverage (the posterior mass the diagnoses cover), once ranked.
        self.ranking: Ranking | None = None

    def set_ranked(self, diagnoses: list[list[str]], probabilities: list[float], ranking: Ranking) -> None:
        """Hold the diagnoses most probable first, with their posteriors (:mod:`mbd.ranking`)."""
        self._expanded = diagnoses
        self.probabilities = probabilities
        self.ranking = ranking

    @property
    def size(self) -> int:
        """The exact number of diagnoses."""
        return self._group.size

    @property
    def groups(self) -> list[list[list[str]]]:
        """The diagnoses as products: each a list of choices, each a sorted list of names."""
        names, rank = self._names, self._rank
        return [
            [[names[c] for c in sorted(choice, key=rank.__getitem__)] for choice in product.choices]
            for product in self._group.products
        ]

    @property
    def diagnoses(self) -> list[list[str]]:
        """Every diagnosis, sorted by size and then by names (expanded on first use)."""
        if self._expanded is None:
            self._expanded = self._sorted(self._group)
        return self._expanded

    def _sorted(self, group: Group) -> list[list[str]]:
        # One sort of rank tuples: a rank is a name's position in name order, so comparing
        # rank tuples compares the sorted name lists; names are looked up, never compared.
        rank = self._rank
        by_name = sorted(range(len(self._names)), key=rank.__getitem__)
        ordered = [self._names[c] for c in by_name]
        rows: list[tuple[int, ...]] = []
        for product in group.products:
            choices = [[rank[c] for c in choice] for choice in product.choices]
            rows.extend(tuple(sorted(pick)) for pick in itertools.product(*choices))
        rows.sort(key=lambda r: (len(r), r))
        return [[ordered[r] for r in row] for row in rows]

    def iter_diagnoses(self) -> Iterator[list[str]]:
        """Every diagnosis once, in the groups' order (each one's names unsorted)."""
        names = self._names
        for pick in self._group:
            yield [names[c] for c in pick]

    def expand(self, limit: int | None = None) -> list[list[str]]:
        """At most ``limit`` diagnoses (all when None), sorted as ``diagnoses`` is."""
        if limit is None or self.size <= limit:
            return self.diagnoses
        if self.probabilities is not None:
            return self.diagnoses[:limit]
        return self._sorted(self._group.restricted(limit))

    @property
    def exit_status(self) -> int:
        """0 no fault, 1 fault diagnosed, 3 no diagnosis within the limits."""
        if self.consistent:
            return 0
        return 1 if self._group else 3

    @property
    def why_none(self) -> str | None:
        """Why there is no diagnosis (exit status 3), None when there is one.

        A search that ran to the end and found none proves that the observations
        contradict the model whatever is assumed faulty; one that a limit stopped
        proves nothing.
        """
        if self.consistent or self._group:
            return None
        if self.complete:
            return "the observations contradict the model whatever is assumed faulty"
        return "a limit (cardinality, time or nodes) stopped the search before it found one"

    def to_json(self, max_diagnoses: int | None = None) -> dict[str, Any]:
        """The contract's object, with ``size`` and ``groups`` beside ``diagnoses``.

        ``diagnoses`` holds every diagnosis, or with ``max_diagnoses`` at most
        that many (see :meth:`expand`); ``size`` and ``groups`` always describe
        the whole group.
        """
        shown = self.expand(max_diagnoses)
        ranked: dict[str, Any] = {}
        if self.probabilities is not None:
            ranked["probabilities"] = [float(f"{p:.6g}") for p in self.probabilities[: len(shown)]]
            if self.ranking is not None:
                ranked["coverage"] = self.ranking.to_json()
        return {
            "model": self.model,
            "consistent": self.consistent,
            "diagnoses": shown,
            **ranked,
            "size": self.size,
            "groups": [
                {"size": product.size, "choices": choices}
                for product, choices in zip(self._group.products, self.groups)
            ],
            "conflicts": self.conflicts,
            "complete": self.complete,
            "engine": self.engine,
            "stats": self.stats,
        }


def _names(theory: Theory, sets: list[frozenset[int]]) -> list[list[str]]:
    names = theory.components
    rows = [sorted(names[i] for i in s) for s in sets]
    unique = {tuple(r) for r in rows}
    return [list(r) for r in sorted(unique, key=lambda r: (len(r), r))]


class Diagnoser:
    """Compile a model once, then diagnose many observation sets.

    >>> d = Diagnoser(load_model("sam_models/robot.xml"))      # doctest: +SKIP
    >>> d.diagnose({"correct(MotionDelta)": False}).diagnoses  # doctest: +SKIP
    [['MO']]
    """

    def __init__(self, model: Model | Theory, engine: str = "auto", prover: str = "auto") -> None:
        if engine not in ENGINES:
            raise UsageError(f"unknown engine {engine!r} (choose from {', '.join(ENGINES)})")
        started = time.perf_counter()
        self.model: Model | None = None if isinstance(model, Theory) else model
        self.theory = model if isinstance(model, Theory) else compile_model(model)
        #: Each component's prior fault probability by name (:mod:`mbd.ranking.priors`); a
        #: supervisor may replace it (priors learnt from the repair history).
        self.priors: dict[str, float] = (
            priors_of(self.model)
            if self.model is not None
            else {name: SOFTWARE_PRIOR for name in self.theory.components}
        )
        self.model_name = self.theory.name
        self.engine_name = self._choose(engine)
        self.engine: Engine = self._build(self.engine_name, prover)
        self._ranks: list[int] | None = None
        self._rank()
        self.compile_seconds = time.perf_counter() - started

    def _choose(self, engine: str) -> str:
        if engine != "auto":
            return engine
        theory = self.theory
        if theory.values or theory.is_horn():
            return "hs-dag"
        if len(theory.components) <= MAXSAT_MIN_COMPONENTS and circuit_of(theory) is None:
            return "hs-dag"
        return "maxsat"

    def _build(self, name: str, prover: str) -> Engine:
        if name == "hs-dag":
            return HsDagEngine(self.theory, prover)
        if self.theory.values:
            raise UsageError("the maxsat engine handles Boolean theories only; use --engine hs-dag")
        try:
            from mbd.search.maxsat import MaxSatEngine
        except ImportError as exc:  # pragma: no cover - shipped with the package
            raise UsageError(f"the maxsat engine is not available: {exc}") from None
        return MaxSatEngine(self.theory)

    def validate(self, observations: Mapping[str, Any], source: str | None = None) -> Observations:
        """Canonical, checked observations (ObservationError names the bad atom)."""
        return validate_observations(observations, self.theory, source)

    def consistent(self, observations: Mapping[str, Any], validated: bool = False) -> bool:
        """True when the observations agree with the model (the empty diagnosis)."""
        return self.diagnose(observations, max_card=0, validated=validated).consistent

    def diagnose(
        self,
        observations: Mapping[str, Any],
        *,
        all_minimal: bool = False,
        max_card: int | None = None,
        timeout: float | None = None,
        max_nodes: int | None = None,
        validated: bool = False,
    ) -> DiagnosisResult:
        """Diagnose one observation set (names checked unless ``validated``).

        ``max_nodes`` bounds the nodes of the hitting-set DAG (``hs-dag`` only).
        """
        if max_card is not None and max_card < 0:
            raise UsageError("max-card must be 0 or more")
        if timeout is not None and timeout <= 0:
            raise UsageError("timeout must be positive")
        limits: dict[str, int] = {}
        if max_nodes is not None:
            if max_nodes < 1:
                raise UsageError("max-nodes must be 1 or more")
            if not isinstance(self.engine, HsDagEngine):
                raise UsageError(f"max-nodes bounds the hs-dag engine, not {self.engine_name}")
            limits["max_nodes"] = max_nodes
        started = time.perf_counter()
        obs: Observations = dict(observations) if validated else self.validate(observations)
        deadline = None if timeout is None else started + timeout
        result: EngineResult = self.engine.diagnose(
            obs, all_minimal=all_minimal, max_card=max_card, deadline=deadline, **limits
        )
        group = result.group
        consistent = group.size == 1 and group.products[0].cardinality == 0
        stats: dict[str, float | int] = {"checks": int(result.stats.get("checks", 0))}
        stats.update({k: v for k, v in result.stats.items() if k not in ("checks", "seconds")})
        stats["size"] = group.size
        stats["compile_seconds"] = round(self.compile_seconds, 6)
        answer = DiagnosisResult(
            model=self.model_name,
            consistent=consistent,
            group=group,
            names=self.theory.components,
            rank=self._rank(),
            conflicts=_names(self.theory, result.conflicts),
            complete=result.complete,
            engine=result.engine or self.engine_name,
            stats=stats,
        )
        stats["seconds"] = round(time.perf_counter() - started, 6)  # the whole call
        return answer

    def rank(self, result: DiagnosisResult, observations: Mapping[str, Any], coverage: bool = True) -> DiagnosisResult:
        """Order ``result``'s diagnoses most probable first and give their posteriors
        (GDE's Bayes rule, :mod:`mbd.ranking.posterior`); ``observations`` validated.
        ``coverage`` False renormalises over the reported diagnoses only (faster)."""
        from mbd.ranking.ranked import rank_result

        return rank_result(self, result, observations, coverage)

    def next_observations(
        self, result: DiagnosisResult, observations: Mapping[str, Any], atoms: Sequence[str] | None = None
    ) -> list[Any]:
        """The unobserved observable atoms by expected entropy, best first
        (:mod:`mbd.ranking.entropy`); ranks ``result`` first if it is not ranked."""
        from mbd.ranking.ranked import next_for_result

        return next_for_result(self, result, observations, atoms)

    def _rank(self) -> list[int]:
        """Each component's position in name order (computed once per theory)."""
        if self._ranks is None:
            names = self.theory.components
            order = sorted(range(len(names)), key=names.__getitem__)
            ranks = [0] * len(names)
            for position, component in enumerate(order):
                ranks[component] = position
            self._ranks = ranks
        return self._ranks


def diagnose(model: Model | Theory, observations: Mapping[str, Any], **options: Any) -> DiagnosisResult:
    """Compile and diagnose in one call (use :class:`Diagnoser` to diagnose many times)."""
    engine = options.pop("engine", "auto")
    return Diagnoser(model, engine=engine).diagnose(observations, **options)
