"""Active tests: an action that makes observations informative, run before a repair when it
would split an ambiguous diagnosis.

A model declares them beside its observers::

    <test name="look" kind="query" key="robot/laser/sweep" reveals="obs_obstacle(l)"
          max-s="2" allowed="phase:idle"/>
    <test name="nudge" kind="query" key="robot/motion/nudge" payload='{"speed": 0.1}'
          sets="drive_command(m)=true" reveals="obs_move(v) obs_wheels(w)" max-s="2"
          allowed="phase:idle phase:stopped" per-episode="1"/>

- ``kind="query"``: a Zenoh query to ``key`` with the JSON ``payload``; its answer carries the
  revealed readings (``{"ok": true, "observations": {"obs_move(v)": false, ...}}``);
- ``reveals``: the atoms the test reads (their earlier values, if any, are replaced);
- ``sets``: atoms the test itself makes true or false while it runs (the robot is commanded
  to move), replacing their earlier values too;
- ``max-s``: the longest the test may take (its cost: it moves the robot, it takes time);
- ``allowed``: the phases of the robot in which it may run (``phase:NAME``, or ``always``);
  a test is never run in a phase it does not name;
- ``per-episode``: how many times it may run in one fault episode (default 1).

The value of a test is the expected entropy of the diagnoses after it (GDE's rule,
de Kleer and Williams 1987, extended to a joint outcome): under each diagnosis ``D``
every assignment ``o`` of the revealed atoms consistent with the observations the test
leaves, plus ``sets``, is equally likely (``1/m_D`` for ``m_D`` such assignments, the
two-valued case of :mod:`mbd.ranking.entropy` generalised); ``P(o) = sum p(D) L(o | D)``
and ``E = sum P(o) H(p(. | o))``. A test is worth running when ``E`` is below the
entropy now; the one of least ``E`` among those allowed is chosen.
"""

from __future__ import annotations

import itertools
import json
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from mbd.errors import ModelError
from mbd.models.attributes import Attributes
from mbd.models.model import Model
from mbd.ranking.consistency import Checker
from mbd.ranking.entropy import entropy

__all__ = [
    "TestSpec",
    "parse_tests",
    "test_observations",
    "expected_entropy_of_test",
    "choose_test",
    "MAX_REVEALED",
    "ZenohTester",
]

#: A test may reveal and set at most this many atoms (its outcomes are enumerated).
MAX_REVEALED = 8
_KEY = re.compile(r"[A-Za-z0-9_@.\-]+(/[A-Za-z0-9_@.\-]+)*")
_PHASE = re.compile(r"phase:[A-Za-z_][A-Za-z0-9_.-]*|always")


@dataclass(frozen=True)
class TestSpec:
    """One declared test (see the module docstring)."""

    __test__ = False  # not a pytest test class

    name: str
    kind: str
    key: str
    reveals: tuple[str, ...]
    max_s: float
    allowed: tuple[str, ...]
    payload: str = "{}"
    sets: tuple[tuple[str, bool], ...] = ()
    per_episode: int = 1

    def allows(self, phase: str) -> bool:
        """Whether the test may run while the robot is in ``phase``."""
        return "always" in self.allowed or f"phase:{phase}" in self.allowed


def parse_tests(model: Model, atoms: Mapping[str, int] | None = None) -> tuple[TestSpec, ...]:
    """The model's ``<test>`` declarations, checked (``atoms``: the theory's, to check names)."""
    out: list[TestSpec] = []
    for decl in model.declarations_named("test"):
        attrs = Attributes("test", decl.attributes, decl.location, source=model.source, error=ModelError)
        attrs.check_known({"name", "kind", "key", "payload", "reveals", "sets", "max-s", "allowed", "per-episode"})
        name = attrs.required("name")
        if any(t.name == name for t in out):
            raise attrs.error(f"a second <test name={name!r}>; test names are unique")
        kind = attrs.required("kind")
        if kind != "query":
            raise attrs.error(f"<test> kind must be 'query', not {kind[:80]!r}")
        key = attrs.required("key")
        if not _KEY.fullmatch(key) or len(key) > 200:
            raise attrs.error(f'<test> needs a Zenoh key (key="a/b"), not {key[:80]!r}')
        payload = attrs.text("payload", "{}")
        try:
            parsed = json.loads(payload)
        except (ValueError, RecursionError):
            parsed = None
        if not isinstance(parsed, dict):
            raise attrs.error(f"<test> payload must be a JSON object, not {payload[:80]!r}")
        reveals = tuple(attrs.required("reveals").split())
        sets: list[tuple[str, bool]] = []
        for item in (attrs.optional("sets") or "").split():
            atom, _, value = item.partition("=")
            if value not in ("true", "false"):
                raise attrs.error(f"<test> sets takes atom=true or atom=false, not {item[:80]!r}")
            sets.append((atom, value == "true"))
        for atom in [*reveals, *(a for a, _ in sets)]:
            if atoms is not None and atom not in atoms:
                raise attrs.error(f"<test name={name!r}> names atom {atom[:80]!r}, which the model does not have")
        if len(reveals) + len(sets) > MAX_REVEALED:
            raise attrs.error(f"<test> may reveal and set at most {MAX_REVEALED} atoms")
        allowed = tuple(attrs.required("allowed").split())
        for token in allowed:
            if not _PHASE.fullmatch(token):
                raise attrs.error(f"<test> allowed takes phase:NAME or always, not {token[:80]!r}")
        out.append(
            TestSpec(
                name,
                kind,
                key,
                reveals,
                attrs.seconds("max-s"),
                allowed,
                payload,
                tuple(sets),
                attrs.integer("per-episode", minimum=1) if attrs.optional("per-episode") else 1,
            )
        )
    return tuple(out)


def test_observations(
    observations: Mapping[str, Any], spec: TestSpec, revealed: Mapping[str, bool] | None = None
) -> dict[str, Any]:
    """The observations after the test: its revealed and set atoms replace earlier values."""
    changed = set(spec.reveals) | {a for a, _ in spec.sets}
    out = {k: v for k, v in observations.items() if k not in changed}
    out.update(dict(spec.sets))
    if revealed:
        out.update({k: v for k, v in revealed.items() if k in spec.reveals})
    return out


def expected_entropy_of_test(
    checker: Checker,
    diagnoses: Sequence[frozenset[int]],
    probabilities: Sequence[float],
    observations: Mapping[str, Any],
    spec: TestSpec,
) -> float:
    """The expected entropy of the diagnoses after the test (module docstring)."""
    checker.set_observations(test_observations(observations, spec))
    outcomes = list(itertools.product((False, True), repeat=len(spec.reveals)))
    table: list[list[float]] = []
    for d in diagnoses:
        row = [1.0 if checker.consistent(d, dict(zip(spec.reveals, o))) else 0.0 for o in outcomes]
        m = sum(row)
        table.append([x / m for x in row] if m else row)
    out = 0.0
    for j in range(len(outcomes)):
        joint = [p * table[i][j] for i, p in enumerate(probabilities)]
        mass = sum(joint)
        if mass > 0:
            out += mass * entropy(joint)
    checker.set_observations(observations)
    return out


def choose_test(
    checker: Checker,
    diagnoses: Sequence[frozenset[int]],
    probabilities: Sequence[float],
    observations: Mapping[str, Any],
    specs: Sequence[TestSpec],
    phase: str,
    runs: Mapping[str, int],
) -> tuple[TestSpec, float] | None:
    """The allowed test of least expected entropy below the entropy now, or None.

    ``runs`` counts the runs of each test in this fault episode; a test that has had its
    ``per-episode`` runs, or that ``phase`` does not allow, is never chosen."""
    now = entropy(probabilities)
    best: tuple[TestSpec, float] | None = None
    for spec in specs:
        if not spec.allows(phase) or runs.get(spec.name, 0) >= spec.per_episode:
            continue
        value = expected_entropy_of_test(checker, diagnoses, probabilities, observations, spec)
        if value < now - 1e-9 and (best is None or value < best[1] - 1e-12):
            best = (spec, value)
    return best


class ZenohTester:
    """Runs a ``kind="query"`` test over a Zenoh session: one query to its ``key`` with its
    ``payload``, answered ``{"ok": true, "observations": {"obs_move(v)": true, ...}}`` within
    ``max-s`` seconds.  The supervisor waits for the answer (a test takes seconds at most);
    no answer in time raises TimeoutError, any other answer is a failed test (None)."""

    __test__ = False

    def __init__(self, session: Any) -> None:
        self.session = session

    def __call__(self, spec: TestSpec) -> dict[str, bool] | None:
        from mbd.errors import LauncherError, StackUnavailableError
        from mbd.repair.zenoh_control import ask

        try:
            answer = ask(self.session, spec.key, json.loads(spec.payload), spec.max_s)
        except StackUnavailableError as problem:
            raise TimeoutError(str(problem)) from None
        except LauncherError:
            return None
        found = answer.get("observations")
        if answer.get("ok") is not True or not isinstance(found, dict):
            return None
        return {str(k): v for k, v in found.items() if isinstance(v, bool)}
