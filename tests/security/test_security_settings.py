"""The security file, the stack's own credentials, the endpoint policy, the access rules, the CA."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from cryptography import x509

from mbd.errors import UsageError
from mbd.robot.keys import ACCESS
from mbd.robot.launcher.router import RefusalFilter
from mbd.security import AccessKeys, acl_config, check_endpoint, default_credentials, load_security
from mbd.security.pki import IDENTITIES, init_security


def test_first_start_makes_private_credentials_and_the_next_reads_the_same(tmp_path: Path) -> None:
    where = tmp_path / "state" / "mbd" / "credentials.toml"
    first = default_credentials(where)
    assert stat.S_IMODE(where.stat().st_mode) == 0o600
    assert stat.S_IMODE(where.parent.stat().st_mode) == 0o700
    assert sorted(first.identities) == ["observer", "operator", "stack", "supervisor"]
    assert all(len(i.password or "") >= 24 for i in first.identities.values())
    again = default_credentials(where)
    assert {n: i.password for n, i in again.identities.items()} == {n: i.password for n, i in first.identities.items()}
    assert first.generated and first.tls is None


@pytest.mark.live
def test_processes_making_the_credentials_at_once_agree(tmp_path: Path) -> None:
    code = (
        "import json, sys; from pathlib import Path; from mbd.security import default_credentials;"
        "s = default_credentials(Path(sys.argv[1]));"
        "print(json.dumps({n: i.password for n, i in s.identities.items()}))"
    )
    where = tmp_path / "mbd" / "credentials.toml"
    runs = [subprocess.Popen([sys.executable, "-c", code, str(where)], stdout=subprocess.PIPE) for _ in range(4)]
    seen = [json.loads(run.communicate(timeout=60)[0]) for run in runs]
    assert all(s == seen[0] for s in seen)
    assert [p.name for p in where.parent.iterdir()] == ["credentials.toml"]  # no temporary left


def test_a_security_file_with_passwords_others_may_read_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "security.toml"
    path.write_text("[identity.ops]\npassword = 'p1'\n")
    for mode in (0o644, 0o640, 0o604):
        path.chmod(mode)
        with pytest.raises(UsageError, match="others may read the passwords"):
            load_security(path)
    path.chmod(0o600)
    assert load_security(path).identities["ops"].password == "p1"
    path.write_text("[access]\ncontrol = ['ops']\n")  # no password in it: any mode
    path.chmod(0o644)
    load_security(path)


def test_credentials_others_may_read_are_refused(tmp_path: Path) -> None:
    where = tmp_path / "credentials.toml"
    default_credentials(where)
    where.chmod(0o644)
    with pytest.raises(UsageError, match="others may read the credentials"):
        default_credentials(where)


@pytest.mark.parametrize(
    ("text", "words", "line"),
    [
        ("[identity.supervisor\npassword = 'x'\n", "not a TOML security file", 1),
        ("[tls]\nmutual = true\n", "[tls] needs root_ca", None),
        ("[tls]\nroot_ca = 'missing.pem'\n", "no such file", None),
        ("[identity.sup]\npassword = 'a:b'\n", "without ':'", None),
        ("[identity.sup]\ncertificate = 'c.pem'\n", "no such file", None),
        ("[access]\ncontrol = ['stack']\n", "must not name 'stack'", None),
        ("[users]\n", "unknown sections: users", None),
        ("[identity.'a b']\npassword = 'x'\n", "may hold only", None),
    ],
)
def test_a_bad_security_file_is_one_line_naming_the_file(
    tmp_path: Path, text: str, words: str, line: int | None
) -> None:
    path = tmp_path / "security.toml"
    path.write_text(text)
    with pytest.raises(UsageError) as caught:
        load_security(path)
    message = str(caught.value)
    assert words in message and str(path) in message and "\n" not in message
    if line is not None:
        assert f"{path}:{line}:" in message


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return init_security(tmp_path_factory.mktemp("pki"), hosts=["10.231.0.1", "robot.local"])


def test_security_init_makes_a_ca_and_certificates_it_signed(made: Path) -> None:
    folder = made.parent
    ca = x509.load_pem_x509_certificate((folder / "ca.pem").read_bytes())
    for name in IDENTITIES:
        certificate = x509.load_pem_x509_certificate((folder / f"{name}.pem").read_bytes())
        certificate.verify_directly_issued_by(ca)
        assert certificate.subject.get_attributes_for_oid(x509.NameOID.COMMON_NAME)[0].value == name
        assert stat.S_IMODE((folder / f"{name}-key.pem").stat().st_mode) == 0o600
    stack = x509.load_pem_x509_certificate((folder / "stack.pem").read_bytes())
    names = stack.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "robot.local" in names.get_values_for_type(x509.DNSName)
    assert {str(a) for a in names.get_values_for_type(x509.IPAddress)} >= {"10.231.0.1", "127.0.0.1"}
    assert stat.S_IMODE(made.stat().st_mode) == 0o600 and stat.S_IMODE((folder / "ca-key.pem").stat().st_mode) == 0o600
    security = load_security(made)
    assert security.tls is not None and security.tls.mutual
    assert sorted(security.identities) == sorted(IDENTITIES)
    assert security.control == ("supervisor", "operator")


def test_security_init_does_not_replace_a_file_without_force(made: Path) -> None:
    with pytest.raises(UsageError, match="exists already"):
        init_security(made.parent)


@pytest.mark.parametrize(
    ("endpoint", "listening", "words"),
    [
        ("tcp/127.0.0.1:7447", False, None),
        ("tcp/[::1]:7447", True, None),
        ("tcp/localhost:7447", False, None),
        ("tcp/10.0.0.5:7447", False, "plain tcp/ is refused there"),
        ("tcp/0.0.0.0:7447", True, "plain tcp/ is refused there"),
        ("tls/10.0.0.5:7447", False, "needs TLS certificates"),
        ("tls/127.0.0.1:7447", False, "needs TLS certificates"),
        ("udp/127.0.0.1:7447", False, "is not one of"),
        ("tcp/127.0.0.1", False, "has no HOST:PORT"),
    ],
)
def test_the_endpoint_policy_without_certificates(
    tmp_path: Path, endpoint: str, listening: bool, words: str | None
) -> None:
    security = default_credentials(tmp_path / "credentials.toml")
    if words is None:
        check_endpoint(endpoint, security, "supervisor", listening)
        return
    with pytest.raises(UsageError, match=words.replace("/", "/").replace("(", r"\(")):
        check_endpoint(endpoint, security, "supervisor", listening)


def test_the_endpoint_policy_with_certificates(made: Path) -> None:
    security = load_security(made)
    check_endpoint("tls/0.0.0.0:7447", security, "stack", listening=True)
    check_endpoint("quic/10.231.0.1:7447", security, "supervisor")
    with pytest.raises(UsageError, match="plain tcp/ is refused"):
        check_endpoint("tcp/10.231.0.1:7447", security, "supervisor")
    with pytest.raises(UsageError, match="a password for identity 'nobody'"):
        check_endpoint("tls/10.231.0.1:7447", security, "nobody")


def test_only_the_control_identities_may_query_the_control_keys(made: Path) -> None:
    security = load_security(made)
    acl = acl_config(security, ACCESS)
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {rule["id"]: rule for rule in acl["rules"]}
    members = {s["id"]: set(s["usernames"]) for s in acl["subjects"]}
    for policy in acl["policies"]:
        (subject,) = policy["subjects"]
        queried = {
            k
            for r in policy["rules"]
            if "query" in rules[r]["messages"] and "ingress" in rules[r]["flows"]
            for k in rules[r]["key_exprs"]
        }
        if members[subject] & {"supervisor", "operator"}:
            assert set(ACCESS.control) <= queried
        elif members[subject] == {"stack"}:
            assert members[subject] == {"stack"}
        elif subject.startswith("service-"):  # a service: only the methods it calls
            assert members[subject] == {subject}
            assert queried - set(ACCESS.read_queries) == set(ACCESS.services[subject.removeprefix("service-")].call)
        else:
            assert not queried & set(ACCESS.control)
            assert members[subject] == {"observer"}
        published = {
            k
            for r in policy["rules"]
            if {"put", "declare_queryable"} & set(rules[r]["messages"]) and "ingress" in rules[r]["flows"]
            for k in rules[r]["key_exprs"]
        }
        if members[subject] & {"supervisor", "operator"}:
            assert published == set(ACCESS.supervisor)  # the supervisor's events, findings and health only
        elif subject.startswith("service-"):  # its own events, traces, methods and fault hook only
            own = ACCESS.services[subject.removeprefix("service-")]
            assert published == {*own.publish, *own.serve}
        elif members[subject] != {"stack"}:
            assert not published  # readers never publish nor serve
    assert {s for s in members if s.startswith("service-")} == {f"service-{c}" for c in ACCESS.services}


def test_the_access_rules_follow_the_file(tmp_path: Path) -> None:
    path = tmp_path / "security.toml"
    path.write_text(
        "[identity.ops]\npassword = 'p1'\n[identity.viewer]\npassword = 'p2'\n[access]\ncontrol = ['ops']\n"
    )
    path.chmod(0o600)
    keys = AccessKeys(
        stack=("a/**",), data=("a/**",), liveliness=("a/alive/**",), read_queries=("a/status",), control=("a/stop",)
    )
    acl = acl_config(load_security(path), keys)
    assert {s["id"]: s["usernames"] for s in acl["subjects"]} == {"control": ["ops"], "read": ["viewer"]}


LOG = [
    "2026-12-15T06:22:34.480634Z TRACE  rx-1 ThreadId(12) zenoh::net::routing::interceptor::access_control: "
    "6846d374 on Interface(lo)+Username(observer)+Transport(Tcp)+6846d374 is unauthorized to Query (ingress) on robot/launcher/stop",
    "2026-12-15T06:22:34.478590Z TRACE ThreadId(07) zenoh::net::routing::interceptor::access_control: "
    "6846d374 on Interface(lo)+Username(observer)+Transport(Tcp)+6846d374 is authorized to Reply (egress) on robot/launcher/status",
]


def _burst(key: str) -> list[str]:
    kinds = ["Query", "Reply", "Put", "Delete", "Declare/Undeclare Queryable"]
    return [f"x access_control: abcd on Username(observer) is unauthorized to {k} (ingress) on {key}" for k in kinds]


def test_the_hub_log_gives_one_line_per_refused_request_and_none_for_evaluations() -> None:
    filtering = RefusalFilter()
    assert filtering.feed(LOG[0], 0.0) == []
    assert filtering.feed(LOG[1], 0.01) == []  # still within the window
    assert filtering.feed(LOG[1], 0.2) == ["access control refused observer: query on robot/launcher/stop"]
    for line in _burst("robot/launcher/processes"):
        assert filtering.feed(line, 1.0) == []
    assert filtering.flush() == []  # a declaration evaluated for every kind: no request
    wrong = "DEBUG acc-0 zenoh_transport::unicast::establishment::accept: UsrPwd extension - Recv OpenSyn. Invalid password."
    none = "DEBUG acc-0 zenoh_transport::unicast::establishment::accept: UsrPwd extension - Recv InitSyn. Expected extension."
    tls = "WARN acc-0 ThreadId(06) zenoh_link_tls::unicast: invalid peer certificate: UnknownIssuer. Hint: increase the system open file limit."
    assert filtering.feed(wrong, 2.0) == ["authentication refused a session with a wrong user or password"]
    assert filtering.feed(none, 2.0) == ["authentication refused a session that presented no credentials"]
    assert filtering.feed(tls, 2.0) == ["TLS refused a link: invalid peer certificate: UnknownIssuer."]
    egress = LOG[0].replace("(ingress)", "(egress)")
    assert filtering.feed(egress, 3.0) == [] and filtering.flush() == []


@pytest.mark.live
def test_security_init_command_refuses_to_overwrite_with_one_line(tmp_path: Path) -> None:
    first = subprocess.run(
        [sys.executable, "-m", "mbd", "security", "init", str(tmp_path / "d")],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ},
    )
    assert first.returncode == 0, first.stderr
    again = subprocess.run(
        [sys.executable, "-m", "mbd", "security", "init", str(tmp_path / "d")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert again.returncode == 2 and again.stderr.count("\n") == 1 and "exists already" in again.stderr
