"""The repair planner on the seed's Figure 6.4 robot and on small hand-made models."""

from __future__ import annotations

import pytest

from mbd.errors import ModelError, UsageError
from mbd.repair import RepairHistory, plan_repair

from .helpers import make_model


def test_deadlocked_mo_stops_be_then_mo_and_starts_mo_then_be(robot):
    plan = plan_repair(robot, [["MO"]])
    assert plan.candidates == (("BE", "MO"),)
    assert plan.chosen == ("BE", "MO")
    assert plan.stop_order == ("BE", "MO")
    assert plan.start_order == ("MO", "BE")


def test_dead_laser_restarts_be_gl_and_laser(robot):
    plan = plan_repair(robot, [["LASER"]])
    assert plan.chosen == ("BE", "GL", "LASER")
    assert plan.start_order == ("LASER", "GL", "BE")
    assert plan.stop_order == ("BE", "GL", "LASER")


def test_dead_wm_restarts_only_wm(robot):
    plan = plan_repair(robot, [["WM"]])
    assert plan.chosen == ("WM",)
    assert plan.start_order == plan.stop_order == ("WM",)


def test_deadlocked_can_restarts_can_and_everything_strongly_depending_on_it(robot):
    plan = plan_repair(robot, [["CAN"]])
    assert plan.chosen == ("BE", "CAN", "KI", "MO", "SO")
    order = plan.start_order
    assert order[0] == "CAN"
    for dependent, on in [("MO", "CAN"), ("SO", "CAN"), ("KI", "CAN"), ("BE", "MO"), ("BE", "KI")]:
        assert order.index(on) < order.index(dependent)
    assert order == ("CAN", "KI", "MO", "BE", "SO")
    assert plan.stop_order == tuple(reversed(order))


def test_nothing_wrong_gives_an_empty_plan(robot):
    plan = plan_repair(robot, [[]])
    assert plan.candidates == ((),)
    assert plan.chosen == () and plan.start_order == () and plan.stop_order == ()


def test_subsets_are_removed_and_candidates_listed_largest_first(robot):
    # R(MO) = {BE, MO} is a subset of R(CAN); R(WM) = {WM} is not.
    plan = plan_repair(robot, [["MO"], ["CAN"], ["WM"]])
    assert plan.candidates == (("BE", "CAN", "KI", "MO", "SO"), ("WM",))
    assert plan.chosen == ("BE", "CAN", "KI", "MO", "SO")


def test_ties_in_size_are_broken_by_names(robot):
    plan = plan_repair(robot, [["PL"], ["WM"], ["BE"]])
    assert plan.candidates == (("BE",), ("PL",), ("WM",))


def test_history_passes_over_a_tried_candidate(robot, tmp_path):
    history = RepairHistory(tmp_path / "history.json")
    history.record(["BE", "MO"], 1.0, "repaired")
    plan = plan_repair(robot, [["MO"], ["WM"]], history)
    assert plan.candidates == (("BE", "MO"), ("WM",))
    assert plan.chosen == ("WM",)
    assert not plan.all_tried


def test_history_with_every_candidate_tried_chooses_their_union(robot, tmp_path):
    history = RepairHistory(tmp_path / "history.json")
    history.record(["BE", "MO"], 1.0, "failed")
    history.record(["WM"], 2.0, "failed")
    plan = plan_repair(robot, [["MO"], ["WM"]], RepairHistory(tmp_path / "history.json"))
    assert plan.all_tried
    assert plan.chosen == ("BE", "MO", "WM")
    # BE depends weakly on WM and strongly on MO, WM weakly on MO.
    assert plan.start_order == ("MO", "WM", "BE")


def test_recovery_closes_the_episode_so_the_same_repair_is_chosen_again(robot, tmp_path):
    history = RepairHistory(tmp_path / "history.json")
    history.record(["BE", "MO"], 1.0, "repaired")
    history.mark_recovered(5.0)
    assert plan_repair(robot, [["MO"]], history).chosen == ("BE", "MO")


def test_weak_dependencies_order_starts_but_force_no_restart():
    model = make_model(["A", "B", "C"], [("B", "A", "weak"), ("C", "B", "strong")])
    assert plan_repair(model, [["A"]]).chosen == ("A",)
    plan = plan_repair(model, [["A"], ["B"]], None)
    assert plan.candidates == (("B", "C"), ("A",))
    history = RepairHistory()
    history.record(["B", "C"], 0.0, "failed")
    history.record(["A"], 0.0, "failed")
    plan = plan_repair(model, [["A"], ["B"]], history)
    assert plan.chosen == ("A", "B", "C") and plan.start_order == ("A", "B", "C")


def test_lexicographic_order_puts_the_smallest_ready_name_first():
    model = make_model(["Z", "Y", "X"], [("X", "Z", "strong")])
    plan = plan_repair(model, [["Z"], ["Y"]])
    history = RepairHistory()
    for candidate in plan.candidates:
        history.record(candidate, 0.0, "failed")
    plan = plan_repair(model, [["Z"], ["Y"]], history)
    assert plan.start_order == ("Y", "Z", "X")


def test_a_dependency_cycle_is_a_model_error_naming_it():
    model = make_model(["A", "B", "C"], [("A", "B", "strong"), ("B", "C", "weak"), ("C", "A", "strong")])
    with pytest.raises(ModelError) as caught:
        plan_repair(model, [["A"]])
    message = str(caught.value)
    assert message.startswith("test.xml:10")
    assert "cycle" in message and "A" in message and "B" in message and "C" in message


def test_a_strong_cycle_does_not_loop():
    model = make_model(["A", "B"], [("A", "B", "strong"), ("B", "A", "strong")])
    with pytest.raises(ModelError, match="cycle"):
        plan_repair(model, [["A"]])


def test_a_diagnosis_naming_an_unknown_component_is_a_usage_error(robot):
    with pytest.raises(UsageError, match="NOPE"):
        plan_repair(robot, [["NOPE"]])


def test_plan_json_has_the_contract_keys(robot):
    data = plan_repair(robot, [["MO"]]).to_json()
    assert data == {
        "diagnoses": [["MO"]],
        "candidates": [["BE", "MO"]],
        "chosen": ["BE", "MO"],
        "stop_order": ["BE", "MO"],
        "start_order": ["MO", "BE"],
        "actions": [],
        "findings": [],
    }


def _hardware_model():
    from mbd.models.model import Component, Declaration, Location

    model = make_model(["CAN", "MO", "BE"], [("MO", "CAN", "strong"), ("BE", "MO", "strong")])
    for name, type_ in [("w", "encoder"), ("m", "motor"), ("env", "environment"), ("l", "laser")]:
        model.components[name] = Component(name=name, type=type_)
    where = Location("test.xml", 50)
    actions = (
        Declaration(
            "action",
            {"type": "encoder", "name": "reset-encoders", "kind": "query", "key": "robot/motion/reset_encoders"},
            (),
            "",
            where,
        ),
        Declaration("action", {"type": "motor", "name": "safe-stop", "kind": "safe-stop"}, (), "", where),
        Declaration("safe-action", {"kind": "stop", "components": "BE MO"}, (), "", where),
    )
    model.declarations.append(Declaration("repair", {}, actions, "", where))
    return model


def test_a_hung_encoder_is_an_action_not_a_restart():
    plan = plan_repair(_hardware_model(), [["w"]])
    assert plan.stop_order == () and plan.start_order == () and plan.findings == ()
    assert plan.to_json()["actions"] == [
        {"component": "w", "action": "reset-encoders", "kind": "query", "key": "robot/motion/reset_encoders"}
    ]


def test_a_dead_motor_is_a_safe_stop_action():
    plan = plan_repair(_hardware_model(), [["m"]])
    assert [(a.component, a.action, a.kind) for a in plan.actions] == [("m", "safe-stop", "safe-stop")]
    assert plan.start_order == ()


def test_a_diagnosis_naming_the_environment_is_a_finding_and_restarts_nothing():
    plan = plan_repair(_hardware_model(), [["env"], ["l"]])
    assert plan.empty and plan.chosen == () and plan.stop_order == () and plan.actions == ()
    assert plan.to_json()["findings"] == [{"diagnosis": ["env"]}, {"diagnosis": ["l"]}]


def test_the_repairable_alternative_of_a_finding_is_still_planned():
    plan = plan_repair(_hardware_model(), [["env"], ["MO"]])
    assert plan.findings == (("env",),) and plan.start_order == ("MO", "BE")


def test_only_managed_components_are_stopped_and_started():
    plan = plan_repair(_hardware_model(), [["CAN"]], managed={"MO", "BE"})
    assert plan.start_order == ("MO", "BE") and plan.chosen == ("BE", "MO")
    assert plan_repair(_hardware_model(), [["CAN"]], managed={"MO", "BE"}).findings == (("CAN",),)


def test_a_pair_declared_weak_and_strong_counts_as_strong():
    model = make_model(["A", "B"], [("B", "A", "weak"), ("B", "A", "strong")])
    assert plan_repair(model, [["A"]]).chosen == ("A", "B")
