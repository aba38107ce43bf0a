"""The campaign's fault schedule, drawn from a seeded generator (``random.Random(seed)``).

A schedule is a list of *episodes*; the campaign waits for the stack to be healthy
between two episodes.  Each episode is one of:

- ``alone``: one fault;
- ``pair``: two software faults on two components, injected at once;
- ``during-repair``: a software fault, then a second one on a component outside the
  first's restart set, injected as soon as the supervisor's repair of the first begins
  (its ``repair-started`` event);
- ``supervisor``: a SIGKILL of the supervisor while all is well, then a new supervisor;
- ``supervisor-mid-repair``: a software fault, then a SIGKILL of the supervisor as soon
  as its repair begins, then a new supervisor, which must complete that repair from the
  history (seed Section 6.4's "storing informations about former actions").

The number of faults counts every injection, the supervisor's SIGKILL included.  The
mix is fixed by quotas (about one in eight faults a supervisor SIGKILL, the first and
every second one mid-repair, a quarter in pairs, a fifth during a repair, the rest alone) so a small
campaign still holds a supervisor SIGKILL; the generator draws the order, the kinds
and the targets.  Hardware faults (``encoder-hang``, ``blocked``) come alone: two
faults that a hardware finding could explain together are not one repair.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Mapping, Sequence

__all__ = [
    "ALL_KINDS",
    "HARDWARE_KINDS",
    "MODES",
    "SOFTWARE_KINDS",
    "SUPERVISOR",
    "Episode",
    "Fault",
    "draw_schedule",
    "fault_count",
    "parse_kinds",
]

#: Faults of a component's processes (robot/faults.py).
SOFTWARE_KINDS = ("kill", "deadlock", "sigstop", "spawn")
#: Faults of the hardware or the environment, switched in the simulator.
HARDWARE_KINDS = ("encoder-hang", "blocked")
#: The SIGKILL of the supervisor itself.
SUPERVISOR = "supervisor"
ALL_KINDS = SOFTWARE_KINDS + HARDWARE_KINDS + (SUPERVISOR,)
MODES = ("alone", "pair", "during-repair", "supervisor", "supervisor-mid-repair")


@dataclass(frozen=True)
class Fault:
    """One injection: ``kind`` on ``target`` (a component, ``w``/``env`` for hardware, ``supervisor``)."""

    kind: str
    target: str

    def text(self) -> str:
        return f"{self.kind}:{self.target}"


@dataclass(frozen=True)
class Episode:
    """The faults injected together (see the module docstring for ``mode``)."""

    mode: str
    faults: tuple[Fault, ...]


def parse_kinds(text: str) -> tuple[str, ...]:
    """``kill,deadlock,...`` checked against :data:`ALL_KINDS` (ValueError names the bad one)."""
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    if not kinds:
        raise ValueError("--kinds names no fault kind")
    for kind in kinds:
        if kind not in ALL_KINDS:
            raise ValueError(f"unknown fault kind {kind[:40]!r} (known: {', '.join(ALL_KINDS)})")
    return tuple(dict.fromkeys(kinds))


def fault_count(schedule: Sequence[Episode]) -> int:
    return sum(len(e.faults) for e in schedule)


def draw_schedule(
    faults: int,
    seed: int,
    kinds: Sequence[str],
    components: Sequence[str],
    hardware: Mapping[str, str] | None = None,
    restart_sets: Mapping[str, frozenset[str]] | None = None,
) -> list[Episode]:
    """``faults`` injections in episodes, the same for the same arguments.

    ``components``: the software targets (components the launcher runs);
    ``hardware``: the target of each hardware kind (``{"encoder-hang": "w", "blocked": "env"}``);
    ``restart_sets``: each component's restart set (itself and what strongly depends on
    it), which the second fault of a ``during-repair`` episode stays out of.
    """
    if faults < 1:
        raise ValueError("a campaign needs at least one fault")
    rng = random.Random(seed)
    software = [k for k in kinds if k in SOFTWARE_KINDS]
    hard = [k for k in kinds if k in HARDWARE_KINDS and (hardware or {}).get(k)]
    targets = sorted(components)
    if (software and not targets) or not (software or hard or SUPERVISOR in kinds):
        raise ValueError("no fault can be drawn: no kind with a target")
    sets = restart_sets or {}
    # the quotas, in faults; what does not fit is drawn alone
    modes: list[str] = []
    left = faults
    if SUPERVISOR in kinds:
        kills = max(1, faults // 8) if faults >= 2 or not (software or hard) else 0
        for n in range(kills):
            mid = bool(software) and n % 2 == 0 and left >= 2
            modes.append("supervisor-mid-repair" if mid else "supervisor")
            left -= 2 if mid else 1
    if len(targets) >= 2 and software:
        for _ in range(faults // 8):
            if left >= 2:
                modes.append("pair")
                left -= 2
        for _ in range(faults // 10):
            if left >= 2:
                modes.append("during-repair")
                left -= 2
    if left > 0 and not (software or hard):
        modes.extend(["supervisor"] * left)
        left = 0
    modes.extend(["alone"] * max(0, left))
    rng.shuffle(modes)

    def software_fault(exclude: frozenset[str] = frozenset()) -> Fault:
        pool = [t for t in targets if t not in exclude] or targets
        return Fault(rng.choice(software), rng.choice(pool))

    schedule: list[Episode] = []
    for mode in modes:
        if mode == "supervisor":
            schedule.append(Episode(mode, (Fault(SUPERVISOR, SUPERVISOR),)))
        elif mode == "supervisor-mid-repair":
            schedule.append(Episode(mode, (software_fault(), Fault(SUPERVISOR, SUPERVISOR))))
        elif mode == "pair":
            first = software_fault()
            schedule.append(Episode(mode, (first, software_fault(frozenset({first.target})))))
        elif mode == "during-repair":
            first = software_fault()
            spread = sets.get(first.target, frozenset()) | {first.target}
            later = software_fault(frozenset(spread) | {t for t in targets if first.target in sets.get(t, ())})
            schedule.append(Episode(mode, (first, later)))
        else:
            choices = software + hard
            kind = rng.choice(choices)
            if kind in HARDWARE_KINDS:
                assert hardware is not None
                schedule.append(Episode(mode, (Fault(kind, hardware[kind]),)))
            else:
                schedule.append(Episode(mode, (Fault(kind, rng.choice(targets)),)))
    return schedule
