"""The diagnosis front-end: one :class:`Diagnoser` per compiled model, many diagnoses.

Engines by name (the default is chosen per model, in the spirit of networkx's
``default_flow_func``):

- ``hs-dag``: Reiter's hitting-set DAG (:mod:`mbd.search.hs_dag`) over LTUR for Horn
  theories, SAT otherwise, plus value propagation;
- ``maxsat``: minimum-cardinality search by MaxSAT (:mod:`mbd.search.maxsat`) for large
  circuits that are not Horn;
- ``auto``: ``hs-dag`` for Horn theories, theories with value components and small
  theories; ``maxsat`` for non-Horn theories with more than
  :data:`MAXSAT_MIN_COMPONENTS` components.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

from mbd.errors import UsageError
from mbd.logic.theory import Theory
from mbd.models.compiler import compile_model
from mbd.models.model import Model
from mbd.models.observations import Observations, validate_observations
from mbd.search.engine import Engine, EngineResult
from mbd.search.hs_dag import HsDagEngine

__all__ = ["Diagnoser", "DiagnosisResult", "diagnose", "ENGINES", "MAXSAT_MIN_COMPONENTS"]

ENGINES = ("auto", "hs-dag", "maxsat")
MAXSAT_MIN_COMPONENTS = 40


@dataclass
class DiagnosisResult:
    """The answer of one diagnosis, in component names (docs/contracts.md section 4)."""

    model: str
    consistent: bool
    diagnoses: list[list[str]]
    conflicts: list[list[str]]
    complete: bool
    engine: str
    stats: dict[str, float | int] = field(default_factory=dict)

    @property
    def exit_status(self) -> int:
        """0 no fault, 1 fault diagnosed, 3 no diagnosis within the limits."""
        if self.consistent:
            return 0
        return 1 if self.diagnoses else 3

    @property
    def why_none(self) -> str | None:
        """Why there is no diagnosis (exit status 3), None when there is one.

        A search that ran to the end and found none proves that the observations
        contradict the model whatever is assumed faulty; one that a limit stopped
        proves nothing.
        """
        if self.consistent or self.diagnoses:
            return None
        if self.complete:
            return "the observations contradict the model whatever is assumed faulty"
        return "a limit (cardinality, time or nodes) stopped the search before it found one"

    def to_json(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "consistent": self.consistent,
            "diagnoses": self.diagnoses,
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
        self.theory = model if isinstance(model, Theory) else compile_model(model)
        self.model_name = self.theory.name
        self.engine_name = self._choose(engine)
        self.engine: Engine = self._build(self.engine_name, prover)
        self.compile_seconds = time.perf_counter() - started

    def _choose(self, engine: str) -> str:
        if engine != "auto":
            return engine
        theory = self.theory
        if theory.values or theory.is_horn() or len(theory.components) <= MAXSAT_MIN_COMPONENTS:
            return "hs-dag"
        try:
            import mbd.search.maxsat  # noqa: F401
        except ImportError:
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
        seconds = time.perf_counter() - started
        diagnoses = _names(self.theory, result.diagnoses)
        consistent = diagnoses == [[]]
        stats: dict[str, float | int] = {"checks": int(result.stats.get("checks", 0))}
        stats.update({k: v for k, v in result.stats.items() if k not in ("checks", "seconds")})
        stats["seconds"] = round(seconds, 6)
        stats["compile_seconds"] = round(self.compile_seconds, 6)
        return DiagnosisResult(
            model=self.model_name,
            consistent=consistent,
            diagnoses=diagnoses,
            conflicts=_names(self.theory, result.conflicts),
            complete=result.complete,
            engine=result.engine or self.engine_name,
            stats=stats,
        )


def diagnose(model: Model | Theory, observations: Mapping[str, Any], **options: Any) -> DiagnosisResult:
    """Compile and diagnose in one call (use :class:`Diagnoser` to diagnose many times)."""
    engine = options.pop("engine", "auto")
    return Diagnoser(model, engine=engine).diagnose(observations, **options)
