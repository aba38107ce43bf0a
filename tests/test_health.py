"""Software observations come from the compiled theory; one function decides health."""

from __future__ import annotations

import json
from pathlib import Path

import mbd
from mbd.health import failed_software_observations, healthy, is_software_observation, software_observations

MODELS = Path(__file__).resolve().parents[1] / "sam_models"


def _observations(name: str) -> dict[str, bool]:
    data: dict[str, dict[str, bool]] = json.loads((MODELS / "obs" / f"{name}.json").read_text())
    return data["observations"]


def test_the_theory_knows_the_software_observations_of_a_sam() -> None:
    theory = mbd.compile_model(mbd.load_model(MODELS / "robot.xml"))
    software = software_observations(theory)
    assert "correct(WorldState)" in software and "correct_processes(WM)" in software
    assert not any(name.startswith(("ok(", "AB(", "ok_num_processes(")) for name in software)
    assert set(_observations("healthy")) <= software


def test_hardware_predicates_and_circuit_nets_are_not_software_observations() -> None:
    drive = mbd.compile_model(mbd.load_model(MODELS / "drive_laser.xml"))
    assert software_observations(drive) == frozenset()
    assert not is_software_observation(drive, "obs_move(v)")


def test_a_connection_named_like_a_predicate_is_classified_by_the_model_not_by_its_spelling(tmp_path: Path) -> None:
    model = tmp_path / "m.xml"
    model.write_text(
        '<model name="m"><component name="A"><output connection="correctness"/></component>'
        "<rule>correctly</rule></model>"
    )
    theory = mbd.compile_model(mbd.load_model(model))
    assert is_software_observation(theory, "correct(correctness)")
    assert not is_software_observation(theory, "correctly")


def test_healthy_needs_every_software_observation_true_and_the_model_consistent() -> None:
    diagnoser = mbd.Diagnoser(mbd.load_model(MODELS / "robot.xml"))
    assert healthy(diagnoser, _observations("healthy"))
    assert healthy(diagnoser, {**_observations("healthy"), "correct(WorldState)": None})  # unknown is no verdict
    spawned = _observations("wm_spawned")
    assert not healthy(diagnoser, spawned)
    assert failed_software_observations(diagnoser.theory, spawned) == ["correct_processes(WM)"]


def test_a_consistent_hardware_observation_set_is_healthy_and_a_contradiction_is_not() -> None:
    diagnoser = mbd.Diagnoser(mbd.load_model(MODELS / "drive_laser.xml"))
    blocked = _observations("blocked_laser")
    assert not healthy(diagnoser, blocked)
    assert healthy(diagnoser, {})


def test_the_supervisors_verdict_and_the_observation_verdict_are_one_function(tmp_path: Path) -> None:
    """:func:`mbd.health.assess` decides; :func:`healthy` is it over the known observations; an atom
    spelled like a software observation that the theory does not declare never fails a system."""
    from mbd.health import assess
    from mbd.repair.process_control import ComponentStatus, ProcessState

    model = tmp_path / "m.xml"
    model.write_text(
        '<model name="m"><component name="A"><output connection="out"/></component><rule>correctly</rule></model>'
    )
    diagnoser = mbd.Diagnoser(mbd.load_model(model))
    theory = diagnoser.theory
    picture = {"correct(out)": True, "correctly": False}
    verdict = assess(picture, True, theory=theory)
    assert verdict.healthy and verdict.false == ()  # "correctly" is no software observation
    assert not assess({"correct(out)": False}, True, theory=theory).healthy
    assert assess({"correct(out)": False}, True, theory=theory).false == ("correct(out)",)
    assert not assess({"correct(out)": None}, True, theory=theory).healthy  # unknown: not yet healthy
    down = ComponentStatus("A", ProcessState.RUNNING, (1, 2), expected=1)  # one process too many
    assert assess(picture, True, [down], theory=theory).components == ("A",)
    assert not assess(picture, True, phase="repairing", theory=theory).healthy
    for observations in ({"correct(out)": True}, {"correct(out)": False}, {"correct(out)": None}, {}):
        known = {a: v for a, v in observations.items() if v is not None}
        expected = assess(
            known, diagnoser.consistent(known, validated=True), theory=theory, nothing_known_is_healthy=True
        ).healthy
        assert healthy(diagnoser, observations) == expected
