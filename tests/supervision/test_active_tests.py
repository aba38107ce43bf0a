"""Active tests in the supervisor, with a mock tester: the blocked robot against a vision fault.

The Section 7.3 setting on the MSL model: the drive command and the wheels say the robot moves,
the vision says it does not; ``{env}`` (blocked) or ``{v}`` (vision).  A declared test that
reads the laser's obstacle reading splits them; the supervisor runs it before planning, says so
in ``test-started`` and ``test`` events, and diagnoses again with what it revealed.
"""

from __future__ import annotations

import random
import shutil
from pathlib import Path
from typing import Any, Mapping

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mbd
from mbd.errors import ModelError
from mbd.ranking.consistency import Checker
from mbd.ranking.observable import is_internal
from mbd.supervision import EventKind
from mbd.supervision.active_tests import TestSpec, expected_entropy_of_test, parse_tests
from mbd.supervision.supervisor import Supervisor
from tests.budget import examples

from ..search.test_diagnosis_against_bruteforce import random_sam

MODELS = Path(__file__).resolve().parents[2] / "sam_models"
LOOK = (
    '<test name="look" kind="query" key="robot/laser/sweep" reveals="obs_obstacle(l)" max-s="2" allowed="phase:idle"/>'
)


def model_with(tmp_path: Path, tests: str) -> mbd.Model:
    shutil.copy(MODELS / "msl.xml", tmp_path / "msl.xml")
    path = tmp_path / "msl_tests.xml"
    path.write_text(f'<model name="msl-tests" format="1"><include href="msl.xml"/>{tests}</model>')
    return mbd.load_model(path)


def picture(model: mbd.Model) -> dict[str, bool | None]:
    atoms = [a for a in mbd.Diagnoser(model).theory.index if a.startswith(("correct(", "correct_processes("))]
    out: dict[str, bool | None] = {a: True for a in atoms}
    out.update({"drive_command(m)": True, "obs_wheels(w)": True, "obs_move(v)": False})
    return out


class MockTester:
    def __init__(self, answer: Mapping[str, bool] | None = None, error: BaseException | None = None) -> None:
        self.answer, self.error = answer, error
        self.calls: list[str] = []

    def __call__(self, spec: TestSpec) -> Mapping[str, bool] | None:
        self.calls.append(spec.name)
        if self.error is not None:
            raise self.error
        return self.answer


def run(model: mbd.Model, tester: Any, phase: str = "idle") -> Supervisor:
    software = frozenset(n for n, c in model.components.items() if c.type is None)
    sup = Supervisor(model, managed=software, stable=1.0, settle_for=1.0, tester=tester, robot_phase=lambda: phase)
    sup.update(picture(model), 0.0)
    sup.update({}, 2.0)
    return sup


def kinds(sup: Supervisor) -> list[str]:
    return [e.KIND.value for e in sup.events if e.KIND is not EventKind.OBSERVATION]


def test_a_test_that_sees_the_obstacle_leaves_the_blocked_robot_alone(tmp_path: Path) -> None:
    model = model_with(tmp_path, LOOK)
    tester = MockTester({"obs_obstacle(l)": True})
    sup = run(model, tester)
    assert tester.calls == ["look"]
    assert kinds(sup) == ["test-started", "test", "diagnosis", "finding"]  # {env}: nothing to restart
    started = next(e for e in sup.events if e.KIND is EventKind.TEST_STARTED)
    assert [list(d) for d in started.diagnoses] == [["env"], ["v"]]  # type: ignore[attr-defined]
    assert started.expected_entropy < started.entropy  # type: ignore[attr-defined]
    done = next(e for e in sup.events if e.KIND is EventKind.TEST)
    assert done.outcome == "ok" and dict(done.revealed) == {"obs_obstacle(l)": True}  # type: ignore[attr-defined]
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert [list(d) for d in diagnosis.diagnoses] == [["env"]]  # type: ignore[attr-defined]


def test_a_clear_laser_leaves_both_since_a_blocked_robot_need_not_see_its_obstacle(tmp_path: Path) -> None:
    # {v} predicts no obstacle; {env} predicts nothing (an abnormal environment may hide it)
    tester = MockTester({"obs_obstacle(l)": False})
    sup = run(model_with(tmp_path, LOOK), tester)
    assert tester.calls == ["look"]
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert [list(d) for d in diagnosis.diagnoses] == [["env"], ["v"]]  # type: ignore[attr-defined]


def test_no_test_in_a_phase_the_model_does_not_allow(tmp_path: Path) -> None:
    tester = MockTester({"obs_obstacle(l)": True})
    sup = run(model_with(tmp_path, LOOK), tester, phase="playing")
    assert tester.calls == [] and "test-started" not in kinds(sup)
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert [list(d) for d in diagnosis.diagnoses] == [["env"], ["v"]]  # type: ignore[attr-defined]


def test_a_test_that_would_split_nothing_is_not_run(tmp_path: Path) -> None:
    useless = '<test name="ping" kind="query" key="robot/ping" reveals="correct(CAN_1)" max-s="1" allowed="always"/>'
    tester = MockTester({"correct(CAN_1)": True})
    run(model_with(tmp_path, useless), tester)
    assert tester.calls == []


def test_a_test_that_times_out_is_reported_and_the_repair_goes_on(tmp_path: Path) -> None:
    tester = MockTester(error=TimeoutError("no answer within 2 s"))
    sup = run(model_with(tmp_path, LOOK), tester)
    done = next(e for e in sup.events if e.KIND is EventKind.TEST)
    assert done.outcome == "timeout"  # type: ignore[attr-defined]
    assert "diagnosis" in kinds(sup)


def test_at_most_one_run_per_episode(tmp_path: Path) -> None:
    model = model_with(tmp_path, LOOK)
    tester = MockTester(None)  # the test fails: the diagnosis stays ambiguous
    sup = run(model, tester)
    sup._diagnose(dict(sup._snapshot), 3.0)  # the same episode, diagnosed again
    assert tester.calls == ["look"]


@pytest.mark.parametrize(
    "bad, what",
    [
        ('<test name="t" kind="shell" key="a/b" reveals="obs_move(v)" max-s="1" allowed="always"/>', "kind"),
        ('<test name="t" kind="query" key="a/b" reveals="nothing(x)" max-s="1" allowed="always"/>', "atom"),
        ('<test name="t" kind="query" key="a/b" reveals="obs_move(v)" max-s="1" allowed="when:idle"/>', "allowed"),
        ('<test name="t" kind="query" key="a/b" reveals="obs_move(v)" max-s="0" allowed="always"/>', "max-s"),
    ],
)
def test_bad_test_declarations_are_model_errors(tmp_path: Path, bad: str, what: str) -> None:
    model = model_with(tmp_path, bad)
    with pytest.raises(ModelError, match=what):
        parse_tests(model, mbd.Diagnoser(model).theory.index)


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_a_test_revealing_one_atom_is_worth_what_next_says(seed: int) -> None:
    """With one revealed atom and nothing set, a test's expected entropy is the atom's
    (checked against brute force in tests/ranking)."""
    model, observations = random_sam(random.Random(seed))
    diagnoser = mbd.Diagnoser(model)
    known = {k: v for k, v in observations.items() if k in diagnoser.theory.index}
    result = diagnoser.diagnose(known, all_minimal=True)
    if result.size < 2:
        return
    atoms = [a for a in diagnoser.theory.atoms[1:] if not is_internal(a) and a not in known]
    upcoming = diagnoser.next_observations(result, known, atoms)
    checker = Checker(diagnoser.theory)
    checker.set_observations(known)
    index = diagnoser.theory.component_index
    sets = [frozenset(index[n] for n in d) for d in result.diagnoses]
    assert result.ranking is not None
    probabilities = result.ranking.normalized()
    for candidate in upcoming:
        spec = TestSpec(candidate.atom, "query", "a/b", (candidate.atom,), 1.0, ("always",))
        value = expected_entropy_of_test(checker, sets, probabilities, known, spec)
        assert value == pytest.approx(candidate.expected_entropy, abs=1e-9)


@pytest.mark.live
def test_a_query_test_over_real_zenoh_on_loopback() -> None:
    """The Zenoh tester asks the test's key and reads the observations of the answer."""
    import json as _json
    import time

    from mbd.observers.session import free_endpoint, open_session
    from mbd.supervision.active_tests import ZenohTester

    endpoint = free_endpoint()
    robot = open_session(listen=[endpoint])
    asked: list[dict[str, object]] = []

    def answer(query: Any) -> None:
        asked.append(_json.loads(query.payload.to_string()))
        query.reply(query.key_expr, _json.dumps({"ok": True, "observations": {"obs_obstacle(l)": True, "x": 3}}))

    queryable = robot.declare_queryable("robot/laser/sweep", answer)
    supervisor_side = open_session(connect=[endpoint])
    try:
        time.sleep(0.3)
        tester = ZenohTester(supervisor_side)
        spec = TestSpec(
            "look", "query", "robot/laser/sweep", ("obs_obstacle(l)",), 2.0, ("always",), payload='{"sweep": 1}'
        )
        assert tester(spec) == {"obs_obstacle(l)": True}
        assert asked == [{"sweep": 1}]
        silent = TestSpec("quiet", "query", "robot/nobody/here", ("obs_obstacle(l)",), 0.5, ("always",))
        with pytest.raises(TimeoutError):
            tester(silent)
    finally:
        queryable.undeclare()
        supervisor_side.close()
        robot.close()
