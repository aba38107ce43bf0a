"""The <repair> and <launch> elements: parsing, defaults and errors that name file and line."""

from __future__ import annotations

import sys

import pytest

from mbd.errors import RepairError
from mbd.models.model import Declaration, Location
from mbd.repair import Budget, Readiness, RepairPolicy, SafeAction, parse_launch_specs, parse_policy

from .helpers import figure_6_4


def decl(tag, line, children=(), text="", **attributes):
    return Declaration(
        tag, {k.replace("_", "-"): v for k, v in attributes.items()}, tuple(children), text, Location("robot.xml", line)
    )


def with_declarations(*decls):
    model = figure_6_4()
    model.declarations.extend(decls)
    return model


def test_model_without_repair_element_has_the_default_restart_budget():
    from mbd.repair import DEFAULT_BUDGET, DEFAULT_POLICY

    policy = parse_policy(figure_6_4())
    assert policy == DEFAULT_POLICY and policy != RepairPolicy()
    assert policy.budget("MO") == Budget(DEFAULT_BUDGET.restarts, DEFAULT_BUDGET.within, "MO")
    assert RepairPolicy().budget("MO") is None
    assert policy.stop_timeout("MO") is None and policy.ready_timeout("MO", 7.0) == 7.0


def test_full_repair_element_is_read():
    model = with_declarations(
        decl(
            "repair",
            40,
            [
                decl("budget", 41, restarts="3", within_s="60"),
                decl("budget", 42, component="MO", restarts="2", within_s="30"),
                decl("stop", 43, component="MO", timeout_s="2"),
                decl("stop", 44, timeout_s="1"),
                decl("start", 45, component="LASER", ready_timeout_s="20"),
                decl("safe-action", 46, kind="stop", components="BE MO"),
                decl("safe-action", 47, kind="stop-restart-set"),
            ],
        )
    )
    policy = parse_policy(model)
    assert policy.stack_budget == Budget(3, 60.0, None, Location("robot.xml", 41))
    assert policy.budgets["MO"].restarts == 2 and policy.budgets["MO"].within == 30.0
    assert policy.stop_timeout("MO") == 2.0 and policy.stop_timeout("BE") == 1.0
    assert policy.ready_timeout("LASER", 10.0) == 20.0 and policy.ready_timeout("MO", 10.0) == 10.0
    assert [a.kind for a in policy.safe_actions] == ["stop", "stop-restart-set"]
    assert policy.safe_actions[0].components == ("BE", "MO")


@pytest.mark.parametrize(
    "child, message",
    [
        (decl("budget", 51, restarts="-1", within_s="60"), "restarts must be a whole number"),
        (decl("budget", 51, restarts="two", within_s="60"), "restarts must be a whole number"),
        (decl("budget", 51, restarts="2", within_s="0"), "within-s must be a positive number"),
        (decl("budget", 51, restarts="2"), "needs the attribute 'within-s'"),
        (decl("budget", 51, component="XX", restarts="2", within_s="3"), "'XX'"),
        (decl("budget", 51, restarts="2", within_s="3", period="4"), "unknown attribute 'period'"),
        (decl("stop", 51, component="MO", timeout_s="soon"), "timeout-s must be a number of seconds, 0 or more"),
        (decl("start", 51, ready_timeout_s="0"), "ready-timeout-s must be a positive"),
        (decl("safe-action", 51, kind="explode"), "kind must be one of"),
        (decl("safe-action", 51, kind="stop"), "needs components"),
        (decl("safe-action", 51, kind="stop", components="MO NOPE"), "'NOPE'"),
        (decl("restart", 51), "may hold <budget>"),
        (decl("budget", 51, restarts="\u00b2", within_s="60"), "restarts must be a whole number"),
        (decl("action", 51, kind="query", key="a/b"), "needs a component or a type"),
        (decl("action", 51, type="warp-drive", kind="query", key="a/b"), "no component of the model has"),
        (decl("action", 51, component="MO", kind="reboot"), "kind must be one of"),
        (decl("action", 51, component="MO", kind="query"), "needs a Zenoh key"),
        (decl("action", 51, component="MO", kind="query", key="a b"), "needs a Zenoh key"),
        (decl("action", 51, component="MO", kind="query", key="a/b", payload="[1]"), "payload must be a JSON"),
        (decl("action", 51, component="MO", kind="safe-stop", key="a/b"), "takes no key"),
        (decl("action", 51, component="MO", kind="safe-stop"), "needs a <safe-action>"),
    ],
)
def test_bad_repair_children_are_errors_naming_file_and_line(child, message):
    with pytest.raises(RepairError) as caught:
        parse_policy(with_declarations(decl("repair", 50, [child])))
    assert str(caught.value).startswith("robot.xml:51: ")
    assert message in str(caught.value)


def test_a_second_budget_for_the_same_component_is_an_error():
    model = with_declarations(
        decl(
            "repair",
            50,
            [
                decl("budget", 51, component="MO", restarts="1", within_s="5"),
                decl("budget", 52, component="MO", restarts="2", within_s="5"),
            ],
        )
    )
    with pytest.raises(RepairError, match=r"robot.xml:52: a second <budget> for component MO"):
        parse_policy(model)


def test_two_repair_elements_are_an_error():
    with pytest.raises(RepairError, match="robot.xml:60: a model may have one <repair>"):
        parse_policy(with_declarations(decl("repair", 50), decl("repair", 60)))


def test_launch_element_is_read_with_args_env_and_cwd():
    model = with_declarations(
        decl(
            "launch",
            70,
            [
                decl("arg", 71, text="--port"),
                decl("arg", 72, text="7447"),
                decl("env", 73, name="MBD_LOG", value="info"),
            ],
            component="MO",
            command="python -m mbd.robot.services.motion",
            processes="2",
            stop_timeout_s="0.5",
            ready="alive:0.25",
            ready_timeout_s="4",
            cwd="run",
        )
    )
    (spec,) = parse_launch_specs(model)
    assert spec.component == "MO"
    assert spec.argv == (sys.executable, "-m", "mbd.robot.services.motion", "--port", "7447")
    assert spec.env == {"MBD_LOG": "info"} and spec.environment()["MBD_LOG"] == "info"
    assert spec.processes == 2 and spec.stop_timeout == 0.5 and spec.ready_timeout == 4.0
    assert spec.ready == Readiness.alive(0.25)
    assert spec.cwd is not None and spec.cwd.endswith("/run")
    assert spec.location == Location("robot.xml", 70)


def test_launch_readiness_by_command():
    model = with_declarations(decl("launch", 70, component="MO", command="sleep 9", ready="command:test -e /tmp/x"))
    (spec,) = parse_launch_specs(model)
    assert spec.ready.kind == "command" and spec.ready.command == ("test", "-e", "/tmp/x")


@pytest.mark.parametrize(
    "attributes, message",
    [
        ({"command": "sleep 9"}, "needs the attribute 'component'"),
        ({"component": "NOPE", "command": "sleep 9"}, "'NOPE'"),
        ({"component": "MO"}, "needs a command"),
        ({"component": "MO", "command": "sleep 'unclosed"}, "does not parse"),
        ({"component": "MO", "command": "sleep 9", "processes": "0"}, "processes must be"),
        ({"component": "MO", "command": "sleep 9", "ready": "eventually"}, "ready must be"),
        ({"component": "MO", "command": "sleep 9", "stop-timeout-s": "-2"}, "stop-timeout-s must be"),
        ({"component": "MO", "command": "sleep 9", "restart": "always"}, "unknown attribute 'restart'"),
    ],
)
def test_bad_launch_elements_are_errors_naming_file_and_line(attributes, message):
    model = with_declarations(Declaration("launch", attributes, (), "", Location("robot.xml", 80)))
    with pytest.raises(RepairError) as caught:
        parse_launch_specs(model)
    assert str(caught.value).startswith("robot.xml:80: ") and message in str(caught.value)
    with pytest.raises(RepairError):  # mbd validate calls parse_policy, which checks <launch> too
        parse_policy(model)


def test_two_launch_elements_for_one_component_are_an_error():
    model = with_declarations(
        decl("launch", 80, component="MO", command="a"), decl("launch", 81, component="MO", command="b")
    )
    with pytest.raises(RepairError, match=r"robot.xml:81: component MO has a second <launch> \(first at line 80\)"):
        parse_launch_specs(model)


def test_safe_action_and_budget_reject_impossible_values_from_python():
    with pytest.raises(ValueError):
        Budget(1, 0.0)
    with pytest.raises(ValueError):
        SafeAction("explode")
