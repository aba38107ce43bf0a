"""``mbd diagnose --explain`` and :func:`mbd.explain.explain`: why each component is suspected.

The seed's examples give the conflicts the seed names; on random models the
observations an explanation rests on are checked, by brute force, to make the
conflict a conflict on their own.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mbd
from mbd.explain import explain
from tests.budget import examples

from .search.bruteforce import BruteForce
from .search.test_diagnosis_against_bruteforce import random_sam, random_typed

MODELS = Path(__file__).resolve().parents[1] / "sam_models"


def run(model: str, obs: str, **options: Any) -> mbd.explain.Explanation:
    observations = json.loads((MODELS / "obs" / f"{obs}.json").read_text())["observations"]
    return explain(mbd.load_model(str(MODELS / f"{model}.xml")), observations, **options)


def conflicts(explanation: mbd.explain.Explanation) -> list[list[str]]:
    return sorted(list(c.components) for c in explanation.conflicts)


def test_deadlocked_mo_is_suspected_because_its_output_is_wrong_while_its_input_is_right() -> None:
    explanation = run("robot", "mo_deadlock")
    assert conflicts(explanation) == [["MO"]] and dict(explanation.suspects) == {"MO": (0,)}
    [conflict] = explanation.conflicts
    assert dict(conflict.observations) == {"correct(CAN_1)": True, "correct(MotionDelta)": False}
    for words in (
        "correct(MotionDelta) is false",
        "MotionDelta is an output of MO with input CAN_1",
        "correct(CAN_1) is true",
        "so MO is faulty",
    ):
        assert words in conflict.summary
    assert conflict.steps[-1].concludes == "contradiction"
    assert "AB(" not in conflict.summary and "ok(" not in conflict.summary  # the model's words, not clauses


def test_unobserved_can_leaves_can_or_mo() -> None:
    explanation = run("robot", "motion_only")
    assert conflicts(explanation) == [["CAN", "MO"]]
    assert set(explanation.suspects) == {"CAN", "MO"}
    summary = explanation.conflicts[0].summary
    assert "CAN_1 is an output of CAN" in summary and "one of CAN or MO is faulty" in summary


def test_polybox_conflicts_are_the_seeds_with_the_values_that_clash() -> None:
    explanation = run("polybox", "polybox", all_minimal=True)
    assert conflicts(explanation) == [["A1", "A2", "M1", "M3"], ["A1", "M1", "M2"]]
    first = next(c for c in explanation.conflicts if c.components == ("A1", "M1", "M2"))
    texts = [s.text for s in first.steps]
    assert "M1 is a multiplier (x = a × c): x = a × c = 3 × 2 = 6" in texts
    assert "M2 is a multiplier (y = b × d): y = b × d = 2 × 3 = 6" in texts
    assert texts[-1].endswith("f = x + y = 6 + 6 = 12, but f = 10")
    assert dict(first.observations) == {"a": 3, "b": 2, "c": 2, "d": 3, "f": 10}
    assert set(explanation.suspects) == {"A1", "A2", "M1", "M2", "M3"}


def test_blocked_drive_seen_by_vision_names_the_rules_of_motor_wheels_and_camera() -> None:
    explanation = run("drive_vision", "blocked_vision", all_minimal=True)
    assert conflicts(explanation) == [["env", "m", "v"], ["env", "v", "w"]]
    motor = next(c for c in explanation.conflicts if c.components == ("env", "m", "v"))
    assert dict(motor.observations) == {"drive_command(m)": True, "obs_move(v)": False}
    assert "the rule 'drive_command(m) iff motor_on(m)', which holds while m works" in motor.summary
    assert "the rule 'wheels_rotating(m) implies movement', which holds while env works" in motor.summary


def test_blocked_drive_with_laser_puts_env_in_every_conflict() -> None:
    explanation = run("drive_laser", "blocked_laser", all_minimal=True)
    found = conflicts(explanation)
    for seed_conflict in (["env", "l", "m"], ["env", "l", "w"], ["env", "m", "v"], ["env", "v", "w"]):
        assert seed_conflict in found
    laser = next(c for c in explanation.conflicts if c.components == ("env", "l", "m"))
    assert laser.observations["obs_obstacle(l)"] is True
    assert "movement implies not obstacle" in laser.summary
    assert all("env" in c.components for c in explanation.conflicts)


def test_consistent_observations_explain_nothing() -> None:
    explanation = run("robot", "healthy")
    assert explanation.conflicts == () and dict(explanation.suspects) == {}
    assert mbd.explain.render_explanation(explanation)[0].startswith("nothing is suspected")


SETTINGS = settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check_explanations(model: mbd.Model, observations: dict[str, bool], horn: bool) -> None:
    theory = mbd.compile_model(model)
    known = {k: v for k, v in observations.items() if k in theory.index}
    explanation = explain(model, known, all_minimal=True)
    for conflict in explanation.conflicts:
        used = {k: v for k, v in conflict.observations.items()}
        assert set(used) <= set(known) and all(known[k] == v for k, v in used.items())
        # independent check: those observations alone make it a conflict
        assert BruteForce(model, used).is_conflict(frozenset(conflict.components)), (model, known, conflict)
        if horn:  # unit propagation is complete for Horn clauses: the chain ends in the contradiction
            assert conflict.steps[-1].concludes == "contradiction"


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_random_sam_explanations_rest_on_observations_that_make_the_conflict(seed: int) -> None:
    model, observations = random_sam(random.Random(seed))
    check_explanations(model, observations, horn=True)


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_random_typed_explanations_rest_on_observations_that_make_the_conflict(seed: int, horn: bool) -> None:
    model, observations = random_typed(random.Random(seed), horn_only=horn)
    check_explanations(model, observations, horn=horn)


def run_mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.live
def test_mbd_diagnose_explain_prints_the_chain_in_text_and_json() -> None:
    model, obs = str(MODELS / "robot.xml"), str(MODELS / "obs" / "mo_deadlock.json")
    text = run_mbd("diagnose", model, obs, "--explain")
    assert text.returncode == 1 and text.stderr == ""
    assert "MO is suspected: it is in conflict 1 {MO}" in text.stdout
    assert "MotionDelta is an output of MO with input CAN_1" in text.stdout
    done = run_mbd("diagnose", model, obs, "--explain", "--format", "json")
    assert done.returncode == 1
    data = json.loads(done.stdout)
    assert data["diagnoses"] == [["MO"]]  # the contract's object, with the explanation added
    [conflict] = data["explanation"]["conflicts"]
    assert conflict["components"] == ["MO"] and conflict["observations"] == {
        "correct(CAN_1)": True,
        "correct(MotionDelta)": False,
    }
    assert data["explanation"]["components"] == {"MO": {"conflicts": [0], "diagnoses": [["MO"]]}}


@pytest.mark.live
def test_mbd_diagnose_explain_bad_observations_is_one_line(tmp_path: Path) -> None:
    obs = tmp_path / "obs.json"
    obs.write_text('{"observations": {"correct(Nope)": false}}')
    done = run_mbd("diagnose", str(MODELS / "robot.xml"), str(obs), "--explain")
    assert done.returncode == 2 and done.stdout == "" and len(done.stderr.strip().splitlines()) == 1
