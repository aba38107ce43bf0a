"""Each service of the stack has its own identity on the hub, and may use only its own keys.

A real hub (the stack's router configuration, default credentials) on loopback and real
Zenoh sessions, configured by hand with one service's user name and password, as a
compromised service holding its own credentials would: every service puts on every other
service's keys, declares every other service's queryables and liveliness tokens, and queries
the methods it does not call.  The hub refuses each of these (nothing reaches a subscriber
or a querier), and lets the owner do the same.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import pytest
import zenoh

from mbd.observers.session import free_endpoint
from mbd.robot.keys import ACCESS, SERVICES, alive_key
from mbd.robot.transport import open_router
from mbd.security import Security, default_credentials
from mbd.security.settings import SUPERVISOR, derive_password, service_identity_name

pytestmark = pytest.mark.live  # every test here opens network sessions


def session_as(endpoint: str, user: str, password: str) -> zenoh.Session:
    """A client session presenting ``user``, configured by hand (no project code involved)."""
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return zenoh.open(config)


class Hub:
    """The stack's hub with the default credentials, and one session per service and role."""

    def __init__(self, security: Security) -> None:
        self.security = security
        self.endpoint = free_endpoint()
        self.router = open_router(self.endpoint, security)
        self.sessions: dict[str, zenoh.Session] = {}
        services = security.service_identities(sorted(SERVICES))
        for component in SERVICES:
            identity = services[service_identity_name(component)]
            assert identity.password
            self.sessions[component] = session_as(self.endpoint, identity.name, identity.password)
        for role in ("stack", SUPERVISOR, "observer"):
            identity = security.identities[role]
            assert identity.password
            self.sessions[role] = session_as(self.endpoint, identity.name, identity.password)
        time.sleep(0.5)

    def close(self) -> None:
        for session in self.sessions.values():
            session.close()
        self.router.close()


@pytest.fixture(scope="module")
def hub(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Hub]:
    running = Hub(default_credentials(tmp_path_factory.mktemp("state") / "credentials.toml"))
    try:
        yield running
    finally:
        running.close()


def wait_quiet(seconds: float = 1.0) -> None:
    time.sleep(seconds)


def test_each_service_identity_has_its_own_password_derived_from_the_stacks(hub: Hub) -> None:
    services = hub.security.service_identities(sorted(SERVICES))
    passwords = {identity.password for identity in services.values()}
    assert len(passwords) == len(SERVICES)  # one each, none the stack's
    assert hub.security.identities["stack"].password not in passwords
    stack_password = hub.security.identities["stack"].password
    assert stack_password is not None
    assert services["service-MO"].password == derive_password(stack_password, "service-MO")


def test_a_service_putting_on_another_services_key_never_reaches_a_subscriber(hub: Hub) -> None:
    keys = {key: component for component, own in SERVICES.items() for key in own.publish}
    seen: list[tuple[str, str]] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            seen.append((str(sample.key_expr), json.loads(sample.payload.to_bytes())["from"]))

    reader = hub.sessions["observer"]
    subscribers = [reader.declare_subscriber(key, on_sample) for key in keys]
    subscribers.append(hub.sessions["stack"].declare_subscriber("robot/**", on_sample))  # the launcher reads all
    try:
        time.sleep(0.5)
        attempts = 0
        for component in SERVICES:
            for key in keys:
                hub.sessions[component].put(key, json.dumps({"from": component}))
                attempts += 1
        wait_quiet()
        with lock:
            got = set(seen)
        fakes = {(key, who) for key, who in got if keys[key] != who}
        assert fakes == set(), f"{len(fakes)} of {attempts - len(keys)} fakes reached a subscriber: {sorted(fakes)}"
        reached = {key for key, who in got if keys[key] == who}
        assert reached == set(keys)  # every owner's own sample arrives
    finally:
        for subscriber in subscribers:
            subscriber.undeclare()


def querier_of(key: str) -> str:
    """A session allowed to query ``key``: a service that calls it, else a control identity."""
    for component, own in SERVICES.items():
        if key in own.call:
            return component
    return SUPERVISOR


def test_a_service_declaring_another_services_queryable_is_never_asked(hub: Hub) -> None:
    owners = {key: component for component, own in SERVICES.items() for key in own.serve}
    queryables = []
    for component in SERVICES:
        for key in owners:

            def answer(query: zenoh.Query, who: str = component) -> None:
                query.reply(query.key_expr, json.dumps({"from": who}))

            queryables.append(hub.sessions[component].declare_queryable(key, answer))
    try:
        time.sleep(1.0)
        for key, owner in sorted(owners.items()):
            asker = hub.sessions[querier_of(key)]
            answered: list[str] = []
            for _ in range(3):  # no answer at all is a timeout on a loaded machine: ask again
                answered = [
                    json.loads(r.ok.payload.to_bytes())["from"] for r in asker.get(key, timeout=5.0) if r.ok is not None
                ]
                if answered:
                    break
            assert answered == [owner], f"{key}: answered by {answered}, only {owner} may serve it"
    finally:
        for queryable in queryables:
            queryable.undeclare()


def test_a_service_querying_a_method_it_does_not_call_gets_no_answer(hub: Hub) -> None:
    owners = {key: component for component, own in SERVICES.items() for key in own.serve}
    queryables = [
        hub.sessions[owner].declare_queryable(key, lambda q: q.reply(q.key_expr, "{}")) for key, owner in owners.items()
    ]
    launcher = [
        hub.sessions["stack"].declare_queryable(key, lambda q: q.reply(q.key_expr, "{}"))
        for key in ("robot/launcher/stop", "robot/launcher/restart")
    ]
    try:
        time.sleep(1.0)
        refused: list[str] = []
        allowed: list[str] = []
        for component, own in SERVICES.items():
            for key in [*owners, "robot/launcher/stop", "robot/launcher/restart"]:
                replies = [r for r in hub.sessions[component].get(key, timeout=1.0) if r.ok is not None]
                if key in own.call or key in own.serve:
                    allowed.append(key) if replies else pytest.fail(f"{component} may query {key}: no answer")
                elif replies:
                    refused.append(f"{component} -> {key}")
        assert refused == [], f"answered though not allowed: {refused}"
        assert allowed
    finally:
        for queryable in [*queryables, *launcher]:
            queryable.undeclare()


def test_a_service_declaring_another_services_liveliness_token_is_not_seen(hub: Hub) -> None:
    tokens = {key: component for component, own in SERVICES.items() for key in own.tokens}
    watcher = hub.sessions["observer"]
    impostors = [
        hub.sessions[component].liveliness().declare_token(key)
        for component in SERVICES
        for key in tokens
        if tokens[key] != component
    ]
    try:
        time.sleep(1.0)
        alive = {
            str(r.ok.key_expr) for r in watcher.liveliness().get("robot/alive/**", timeout=2.0) if r.ok is not None
        }
        assert alive == set(), f"tokens of other services seen: {sorted(alive)}"
        owners = [hub.sessions[component].liveliness().declare_token(key) for key, component in tokens.items()]
        time.sleep(1.0)
        alive = {
            str(r.ok.key_expr) for r in watcher.liveliness().get("robot/alive/**", timeout=2.0) if r.ok is not None
        }
        assert alive == set(tokens) == {alive_key(c) for c in SERVICES if c != "sim"}
        for token in owners:
            token.undeclare()
    finally:
        for token in impostors:
            token.undeclare()


def test_the_access_rules_name_every_service_of_the_stack() -> None:
    from mbd.models.reader import load_model
    from mbd.robot.launcher.stack import DEFAULT_MODEL

    model = load_model(DEFAULT_MODEL)
    launched = {c.name for c in model.components.values() if c.type is None}
    assert launched | {"sim"} == set(ACCESS.services)


def test_an_older_credentials_file_with_one_stack_identity_still_gives_every_service_its_own(tmp_path: Path) -> None:
    older = tmp_path / "credentials.toml"
    older.write_text(
        '[identity.stack]\npassword = "an-older-stack-password"\n\n'
        '[identity.supervisor]\npassword = "s"\n\n[access]\ncontrol = ["supervisor"]\n'
    )
    older.chmod(0o600)
    from mbd.security import load_security

    security = load_security(older)
    found: dict[str, Any] = security.service_identities(["CAN", "MO"])
    assert sorted(found) == ["service-CAN", "service-MO"]
    assert found["service-CAN"].password == derive_password("an-older-stack-password", "service-CAN")
