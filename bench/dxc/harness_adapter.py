"""Diagnosers for the DXC'26 organisers' harness: mbd through its public API, and plain RC2.

The harness (``RunDiagnoser.py``, run unchanged from a scratch copy by
``bench/dxc/run_harness.py``) builds one diagnoser, gives it each system with
``newModelFile(path)`` and then each scenario's sensor readings with
``Input(sample, timeout, start_time)``, where ``start_time`` is ``time.time()``
at the start of the scenario and ``timeout`` the soft limit (1 s; a SIGALRM
ends the scenario at 1.1 s and scores it 0).  It reads ``gates`` (the base
class parses the catalog) for the metric's component count.

- :class:`MbdDiagnoser`: ``mbd.Diagnoser(mbd.load_model(catalog))`` once per
  system, then ``diagnose(sample, timeout=time_left)``; the answer is handed
  over as the harness's set of frozensets, built from the compact
  ``DiagnosisResult.groups`` (each product expanded in C) up to the deadline.
- :class:`PlainRc2Diagnoser`: the peer baseline, a fresh RC2 per scenario over
  the same compiled theory, enumerating the minimum-cost models and blocking
  each diagnosis (:class:`mbd.search.maxsat.PlainRc2Engine`).

Every call's wall time and deadline go to the JSON-lines file named by the
environment variable ``MBD_HARNESS_LOG`` (if set), so a run shows how far any
call overshoots its deadline.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import time
from typing import Any

from DiagnosisSystemClass import DiagnosisSystemClass  # type: ignore[import-not-found]  # the harness's

import mbd
from mbd.circuits.netlist import compile_circuit
from mbd.models.dxc import read_system
from mbd.search.maxsat import PlainRc2Engine

__all__ = ["MbdDiagnoser", "PlainRc2Diagnoser", "DIAGNOSERS"]

#: Seconds kept back from the soft limit for handing the answer over, the same for both
#: diagnosers.  A shared machine's scheduler holds a process back: at a load average of
#: 6-8 on two cores, 20 ms of CPU work took 200-300 ms of wall time (measured), and a
#: call past the 1.1 s alarm scores 0 where a cut answer still scores.
HANDOVER = 0.25


class _AlarmHeld:
    """Hold the harness's SIGALRM while a diagnoser works in C code (python-sat).

    The harness ends a late scenario by raising from a SIGALRM handler; raised
    inside a python-sat call, that leaves the solver half torn down (a later
    segmentation fault).  Held here, a due alarm is delivered when the block
    ends, before ``Input`` returns, so the harness still scores the scenario as
    over the limit, and the process survives.
    """

    def __enter__(self) -> _AlarmHeld:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        return self

    def __exit__(self, *exc: object) -> None:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGALRM})


def _log(entry: dict[str, Any]) -> None:
    path = os.environ.get("MBD_HARNESS_LOG")
    if path:
        with open(path, "a", encoding="utf-8") as stream:
            stream.write(json.dumps(entry) + "\n")


def _handed_over(result: mbd.DiagnosisResult, until: float) -> tuple[set[frozenset[str]], bool]:
    """The answer as the harness's set of frozensets, built product by product from ``groups``.

    Each product's diagnoses are made in C (``itertools.product`` and ``frozenset``),
    4,096 at a time with a look at the clock in between, so a group of tens of thousands
    of diagnoses is handed over in a few milliseconds of CPU time.  Past ``until`` the
    set built so far is handed over and the second value is False.
    """
    isolation: set[frozenset[str]] = set()
    for choices in result.groups:
        picks = itertools.product(*choices)
        while True:
            if time.perf_counter() >= until:
                return isolation, False
            before = len(isolation)
            isolation.update(map(frozenset, itertools.islice(picks, 4096)))
            if len(isolation) - before < 4096:
                break
    return isolation, True


class MbdDiagnoser(DiagnosisSystemClass):  # type: ignore[misc]
    """mbd's public API in the harness: one Diagnoser per system."""

    label = "mbd"

    def newModelFile(self, modelFile: str) -> None:  # noqa: N802 - the harness's name
        super().newModelFile(modelFile)
        self.system = os.path.basename(modelFile)
        self.diagnoser = mbd.Diagnoser(mbd.load_model(modelFile))

    def Input(
        self,
        sample: dict[str, bool],
        timeout: float | None = None,  # noqa: N802
        start_time: float | None = None,
    ) -> tuple[bool, set[frozenset[str]]]:
        started = time.perf_counter()
        limit = 1.0 if timeout is None else timeout
        spent = 0.0 if start_time is None else time.time() - start_time
        left = max(0.001, limit - spent - HANDOVER)
        deadline = started + left
        with _AlarmHeld():
            result = self.diagnoser.diagnose(sample, timeout=left)
            isolation, handed_all = _handed_over(result, deadline + HANDOVER / 2)
            seconds = time.perf_counter() - started
            _log(
                {
                    "diagnoser": self.label,
                    "system": self.system,
                    "seconds": seconds,
                    "budget": left,
                    "cardinality": result.stats.get("cardinality"),
                    "call_seconds": result.stats["seconds"],
                    "size": result.size,
                    "complete": result.complete and handed_all,
                }
            )
        return (not result.consistent, isolation)


class PlainRc2Diagnoser(DiagnosisSystemClass):  # type: ignore[misc]
    """The peer baseline: plain RC2 enumeration over the same theory."""

    label = "plain RC2"

    def newModelFile(self, modelFile: str) -> None:  # noqa: N802
        super().newModelFile(modelFile)
        self.system = os.path.basename(modelFile)
        self.theory = compile_circuit(read_system(modelFile))
        self.engine = PlainRc2Engine(self.theory)

    def Input(
        self,
        sample: dict[str, bool],
        timeout: float | None = None,  # noqa: N802
        start_time: float | None = None,
    ) -> tuple[bool, set[frozenset[str]]]:
        started = time.perf_counter()
        limit = 1.0 if timeout is None else timeout
        spent = 0.0 if start_time is None else time.time() - start_time
        left = max(0.001, limit - spent - HANDOVER)
        with _AlarmHeld():
            result = self.engine.diagnose(sample, deadline=started + left)
            names = self.theory.components
            isolation = {frozenset(names[c] for c in d) for d in result.group}
            consistent = result.group.size == 1 and not next(iter(result.group))
            _log(
                {
                    "diagnoser": self.label,
                    "system": self.system,
                    "seconds": time.perf_counter() - started,
                    "budget": left,
                    "size": result.group.size,
                    "complete": result.complete,
                }
            )
        return (not consistent, isolation)


DIAGNOSERS = [("mbd", MbdDiagnoser), ("plain RC2", PlainRc2Diagnoser)]
