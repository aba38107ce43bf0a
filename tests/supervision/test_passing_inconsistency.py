"""A passing inconsistency is no verdict: the health answer says unhealthy for an inconsistency
only once it has stood for the stable window a diagnosis waits for (the patrolling robot's drive
command ahead of its wheels for a few samples is neither diagnosed nor unhealthy)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from hypothesis import given, settings
from hypothesis import strategies as st

import mbd
from mbd.supervision import EventKind, EventLog
from mbd.supervision.loop import SupervisorLoop
from mbd.supervision.supervisor import Supervisor

MSL = mbd.load_model(Path(__file__).resolve().parents[2] / "sam_models" / "msl.xml")
SOFTWARE = frozenset(n for n, c in MSL.components.items() if c.type is None)
SETTLE = 0.6


@dataclass
class Change:
    atom: str
    value: bool | None


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Source:
    def __init__(self, atoms: Sequence[str]) -> None:
        self.atoms = list(atoms)
        self.pending: list[Change] = []

    def step(self, now: float | None = None) -> Sequence[Any]:
        out, self.pending = self.pending, []
        return out

    def known(self) -> Mapping[str, bool]:
        return {}

    def settle_times(self) -> Mapping[str, float]:
        return {atom: SETTLE for atom in self.atoms}

    def shutdown(self) -> None:
        pass


def picture(drive: bool, wheels: bool) -> dict[str, bool]:
    software = {a: True for a in Supervisor(MSL).diagnoser.theory.index if a.startswith("correct")}
    return software | {
        "drive_command(m)": drive,
        "obs_wheels(w)": wheels,
        "obs_move(v)": wheels,
        "obs_obstacle(l)": False,
    }


@settings(max_examples=40, deadline=None)
@given(lasts=st.floats(0.05, 3.0), asked=st.floats(0.0, 3.0))
def test_an_inconsistency_is_unhealthy_exactly_once_it_stood_for_its_stable_window(lasts: float, asked: float) -> None:
    clock = Clock()
    atoms = list(picture(False, False))
    source = Source(atoms)
    sup = Supervisor(MSL, managed=SOFTWARE, settle_times=source.settle_times())
    loop = SupervisorLoop(sup, source, EventLog(), clock=clock)
    source.pending = [Change(a, v) for a, v in picture(False, False).items()]
    loop.step(0.0)
    clock.now = 1.0  # every observation older than its settle time: healthy
    loop.step(1.0)
    assert loop.health().healthy
    window = sup.window.window(picture(True, False))
    source.pending = [Change("drive_command(m)", True)]  # commanded, the wheels not yet turning
    start = 1.0
    loop.step(start)
    t = start
    while t + 0.05 <= start + min(lasts, asked):  # never past the moment asked
        t = round(t + 0.05, 6)
        clock.now = t
        loop.step(t)
    ended = lasts <= asked
    if ended:  # the wheels follow: consistent again
        source.pending = [Change("obs_wheels(w)", True), Change("obs_move(v)", True)]
        clock.now = t = start + lasts
        loop.step(t)
    clock.now = start + asked
    verdict = loop.health()
    # brute force: unhealthy exactly while an inconsistency that has lasted its whole window stands
    standing = not ended and asked >= window
    assert verdict.healthy == (not standing), (lasts, asked, window, verdict)
    assert verdict.inconsistent == standing
    if lasts < window:
        assert EventKind.DIAGNOSIS not in [e.KIND for e in loop.log.events()]
