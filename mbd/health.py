"""Is the system healthy?  Decided here and only here: :func:`assess`.

The compiler records which atoms are software observations
(:attr:`mbd.logic.theory.Theory.observation_kinds`): ``correct(e)`` of every
connection and ``correct_processes(x)`` of every SAM component (seed Section
6.2); hardware and environment predicates and circuit nets are the other
observations.  The theory says which atoms they are; a name never does.

A system is healthy (seed Section 6.5: the supervisor acts only when an
observation fails) when every observation is known, no software observation is
false, the observations agree with the model (the empty set is a diagnosis), the
supervisor is not in the middle of a repair, and every component the process
control runs is :attr:`~mbd.repair.process_control.ComponentStatus.healthy` (running
its expected number of processes).  The verdict also carries ``escalated``: why
repairs are refused (a spent restart budget), which a healthy system may be too.
``mbd demo`` ends healthy only on this verdict, which the supervisor serves on
``<prefix>/health``; :func:`healthy` is the same verdict over observations alone.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping

from mbd.logic.theory import Theory

if TYPE_CHECKING:  # pragma: no cover
    from mbd.repair.process_control import ComponentStatus
    from mbd.search.diagnose import Diagnoser

__all__ = [
    "Health",
    "assess",
    "healthy",
    "is_software_observation",
    "software_observations",
    "failed_software_observations",
]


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


@dataclass(frozen=True)
class Health:
    """The verdict with its reasons (each empty when healthy)."""

    healthy: bool
    phase: str = "monitoring"
    unknown: tuple[str, ...] = ()
    false: tuple[str, ...] = ()
    inconsistent: bool = False
    components: tuple[str, ...] = ()
    #: Repairs are refused (a restart budget is spent): why, since when, how to acknowledge; "" none.
    escalated: str = ""
    #: Why the supervisor's events are not being written to its event file (empty while they are).
    events_dropped: str = ""

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        for key in ("unknown", "false", "components"):
            data[key] = list(data[key])
        return data

    def reason(self) -> str:
        """One line saying why not (empty when healthy)."""
        parts = []
        if self.phase != "monitoring":
            parts.append(f"supervisor {self.phase}")
        if self.unknown:
            parts.append("unknown: " + ", ".join(self.unknown))
        if self.false:
            parts.append("false: " + ", ".join(self.false))
        if self.inconsistent:
            parts.append("observations contradict the model")
        if self.components:
            parts.append("not running: " + ", ".join(self.components))
        if self.escalated:
            parts.append("escalated: " + self.escalated)
        return "; ".join(parts)


def assess(
    values: Mapping[str, bool | None],
    consistent: bool,
    statuses: Iterable[ComponentStatus] = (),
    phase: str = "monitoring",
    *,
    theory: Theory,
    nothing_known_is_healthy: bool = False,
) -> Health:
    """The health of a system from its observations (None: unknown), their consistency with the
    model, its components' statuses and the supervisor's phase; ``theory`` tells the software
    observations.  With no observation at all the system is not healthy, unless
    ``nothing_known_is_healthy`` (a picture of known observations only, :func:`healthy`)."""
    unknown = tuple(sorted(a for a, v in values.items() if v is None))
    false = tuple(failed_software_observations(theory, values))
    down = tuple(sorted(s.component for s in statuses if not s.healthy))
    seen = bool(values) or nothing_known_is_healthy
    ok = seen and not unknown and not false and consistent and not down and phase == "monitoring"
    return Health(ok, phase, unknown, false, not consistent, down)


def healthy(diagnoser: Diagnoser, observations: Mapping[str, bool | None]) -> bool:
    """:func:`assess` over the known observations alone: no software observation is false and
    they are consistent with the model.

    Unknown observations (None), the diagnosis atoms and atoms the model does not have are
    left out; nothing known at all is no fault.
    """
    theory = diagnoser.theory
    diagnosis_atoms = {theory.atoms[a] for a in theory.ab_atoms()}
    known = {
        atom: value
        for atom, value in observations.items()
        if value is not None and atom in theory.index and atom not in diagnosis_atoms
    }
    if failed_software_observations(theory, known):
        return False  # no need to ask the prover
    return assess(
        known, diagnoser.consistent(known, validated=True), theory=theory, nothing_known_is_healthy=True
    ).healthy
