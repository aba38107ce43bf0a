"""Namespaces: the names allowed, the access rules of a robot's router and of a base station's,
and the identity a robot's supervisor presents."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from mbd.errors import UsageError
from mbd.namespace import NAMESPACE_ENV, check_namespace, prefixed, use_namespace
from mbd.robot.keys import ACCESS
from mbd.security import acl_config, load_security
from mbd.security.pki import init_security


@pytest.mark.parametrize("name", ["r1", "robot_2", "base.station-3", "A" * 63])
def test_a_namespace_is_one_key_chunk(name: str) -> None:
    assert check_namespace(name) == name
    assert prefixed(name, "robot/supervisor/events") == f"{name}/robot/supervisor/events"


@pytest.mark.parametrize("name", ["", "a/b", "*", "**", "r 1", "@fault", "-r", ".r", "A" * 64, "r$"])
def test_a_namespace_that_is_not_one_plain_chunk_is_refused_in_one_line(name: str) -> None:
    with pytest.raises(UsageError) as refused:
        check_namespace(name)
    assert "\n" not in str(refused.value) and "namespace" in str(refused.value)


def _rules_of(acl: dict[str, Any], subject: str) -> dict[str, list[str]]:
    [policy] = [p for p in acl["policies"] if p["id"] == subject]
    rules = {r["id"]: r for r in acl["rules"]}
    return {name: rules[name]["key_exprs"] for name in policy["rules"]}


@pytest.fixture(scope="module")
def fleet_security(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return init_security(tmp_path_factory.mktemp("pki"), robots=["r1", "r2"])


def test_a_robots_router_lets_only_its_own_identities_control_it(fleet_security: Path) -> None:
    security = load_security(fleet_security)
    assert security.robots == {"r1": ("supervisor-r1", "operator"), "r2": ("supervisor-r2", "operator")}
    acl = acl_config(security, ACCESS, "r1")
    members = {s["id"]: s.get("usernames", s.get("cert_common_names")) for s in acl["subjects"]}
    assert members["control"] == ["operator", "supervisor-r1"]
    assert "supervisor-r2" in members["read"] and "supervisor" in members["read"]
    assert members["routers"] == ["stack"]  # a linked router shows its certificate only
    control = _rules_of(acl, "control")
    assert all(k.startswith("r1/") for k in control["control-in"] + control["serve-in"])
    assert all(k.startswith("*/") for k in control["read-in"])  # every robot's data is readable
    assert "**" in _rules_of(acl, "stack")["stack"]


def test_a_base_station_lets_the_fleet_wide_identities_control_every_robot(fleet_security: Path) -> None:
    security = load_security(fleet_security)
    acl = acl_config(security, ACCESS, "*")
    members = {s["id"]: s.get("usernames") for s in acl["subjects"]}
    assert members["control"] == ["operator", "supervisor"]
    assert "supervisor-r1" in members["read"]
    assert all(k.startswith("*/") for k in _rules_of(acl, "control")["control-in"])


def test_without_a_namespace_the_rules_are_the_single_stacks(fleet_security: Path) -> None:
    security = load_security(fleet_security)
    acl = acl_config(security, ACCESS)
    assert _rules_of(acl, "control")["control-in"] == list(ACCESS.control)
    assert "routers" not in {s["id"] for s in acl["subjects"]}


def test_a_robots_supervisor_presents_the_robots_own_identity(
    fleet_security: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    security = load_security(fleet_security)
    for name in ("MBD_IDENTITY", NAMESPACE_ENV):  # set, then deleted: undone after the test either way
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    assert security.identity_for("supervisor").name == "supervisor"  # type: ignore[union-attr]
    use_namespace("r2")
    assert security.identity_for("supervisor").name == "supervisor-r2"  # type: ignore[union-attr]
    assert security.identity_for("stack").name == "stack"  # type: ignore[union-attr]


@pytest.mark.live
def test_a_robots_list_that_names_the_stack_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "security.toml"
    path.write_text(
        '[identity.stack]\npassword = "x"\n\n[access]\ncontrol = ["supervisor"]\n\n[access.robots]\nr1 = ["stack"]\n'
    )
    path.chmod(0o600)  # a file with passwords is read only when others may not
    with pytest.raises(UsageError, match="access.robots"):
        load_security(path)
    path.write_text('[access.robots]\nr1 = "supervisor"\n')
    with pytest.raises(UsageError, match="access.robots"):
        load_security(path)
