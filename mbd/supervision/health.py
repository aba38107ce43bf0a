"""Is the supervised system healthy?  Decided here and only here.

Healthy means: every observation known, no ``correct(..)`` observation false, the
observations consistent with the model (the empty diagnosis), the supervisor not
in the middle of a repair, and every component the process control runs running
its expected number of processes.  The verdict also carries ``escalated``: why
repairs are refused (a spent restart budget), which a healthy system may be too.  ``mbd demo`` ends healthy only on this verdict,
which the supervisor serves on ``<prefix>/health``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Iterable, Mapping

from mbd.health import failed_software_observations
from mbd.logic.theory import Theory
from mbd.repair.process_control import ComponentStatus

__all__ = ["Health", "assess"]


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
    theory: Theory | None = None,
) -> Health:
    """The health of a system from its observations, their consistency and its components
    (``theory`` tells the software observations; without it, the ``correct`` atoms)."""
    unknown = tuple(sorted(a for a, v in values.items() if v is None))
    if theory is not None:
        false = tuple(failed_software_observations(theory, values))
    else:
        false = tuple(sorted(a for a, v in values.items() if v is False and a.startswith("correct")))
    down = tuple(sorted(s.component for s in statuses if not s.healthy))
    ok = bool(values) and not unknown and not false and consistent and not down and phase == "monitoring"
    return Health(ok, phase, unknown, false, not consistent, down)
