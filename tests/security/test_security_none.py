"""``--security none``: systems that do not authenticate, reached with no credentials."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mbd.errors import UsageError
from mbd.observers.session import free_port
from mbd.security import (
    NONE,
    PLAIN_REMOTE_ENV,
    SECURITY_ENV,
    check_endpoint,
    load_security,
    no_security,
    resolve_security,
    session_config,
    unauthenticated_config,
    use_security_file,
)

PLAIN_PEER = str(Path(__file__).resolve().parents[1] / "observers" / "plain_peer.py")


def test_none_is_a_security_without_identities_and_the_default_stays_secured(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(SECURITY_ENV, raising=False)
    monkeypatch.delenv(PLAIN_REMOTE_ENV, raising=False)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    assert resolve_security().identities and not resolve_security().none
    none = load_security(NONE)
    assert none.none and not none.identities and none.tls is None and not none.allow_plain_remote
    file = tmp_path / "plain.toml"
    file.write_text('security = "none"\nallow_plain_remote = true\n')
    from_file = load_security(file)
    assert from_file.none and from_file.allow_plain_remote and from_file.source == file


@pytest.mark.parametrize(
    "text, fragment",
    [
        (
            'security = "none"\n[identity.a]\npassword = "x"\n',
            'security = "none" presents no credentials: remove identity',
        ),
        ('security = "weak"\n', "security = 'weak': the only value is \"none\" (or leave it out)"),
        ('security = "none"\nallow_plain_remote = "yes"\n', "allow_plain_remote must be true or false"),
    ],
)
def test_a_wrong_none_file_is_one_line_naming_the_file(tmp_path: Path, text: str, fragment: str) -> None:
    file = tmp_path / "s.toml"
    file.write_text(text)
    with pytest.raises(UsageError) as raised:
        load_security(file)
    assert str(raised.value) == f"{file}: {fragment}"


def test_none_allows_plain_tcp_on_loopback_and_across_hosts_only_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    check_endpoint("tcp/127.0.0.1:7447", no_security(False), "observer")
    check_endpoint("tcp/[::1]:7447", no_security(False), "observer")
    with pytest.raises(UsageError, match="needs --allow-plain-remote"):
        check_endpoint("tcp/192.0.2.7:7447", no_security(False), "observer")
    with pytest.raises(UsageError, match="plain tcp/ only"):
        check_endpoint("tls/127.0.0.1:7447", no_security(False), "observer")
    assert capsys.readouterr().err == ""
    for _ in range(2):
        check_endpoint("tcp/192.0.2.8:7447", no_security(True), "observer")
    warning = capsys.readouterr().err.splitlines()
    assert warning == [
        "mbd: warning: tcp/192.0.2.8:7447 is reached with --security none across hosts:"
        " no authentication, no encryption; anyone on the network can read and send"
    ]


def test_the_none_config_presents_no_credentials_and_the_secured_one_does(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    monkeypatch.delenv(SECURITY_ENV, raising=False)
    plain = json.loads(unauthenticated_config(connect=["tcp/127.0.0.1:7447"]).get_json("transport/auth/usrpwd"))
    assert plain.get("user") is None and plain.get("password") is None and plain.get("dictionary_file") is None
    listening = json.loads(
        session_config(listen=["tcp/127.0.0.1:7447"], security=no_security()).get_json("transport/auth/usrpwd")
    )
    assert listening.get("dictionary_file") is None
    secured = json.loads(session_config(connect=["tcp/127.0.0.1:7447"]).get_json("transport/auth/usrpwd"))
    assert secured["user"] == "observer" and secured["password"]


@pytest.mark.live
def test_use_security_file_none_reaches_the_children(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in (SECURITY_ENV, PLAIN_REMOTE_ENV):  # recorded, so the test's own setting is undone after it
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    use_security_file(NONE, allow_plain_remote=True)
    code = "from mbd.security import resolve_security as r; s = r(); print(s.none, s.allow_plain_remote)"
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert child.stdout.split() == ["True", "True"]


@pytest.mark.live
def test_a_plain_zenoh_peer_is_reached_with_none_and_not_with_credentials(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import zenoh

    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    monkeypatch.delenv(SECURITY_ENV, raising=False)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    peer = subprocess.Popen(
        [sys.executable, PLAIN_PEER, endpoint, "plain/tick", "20"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert peer.stdout is not None and peer.stdout.readline().strip() == "ready"
        for security, linked in ((no_security(), True), (None, False)):
            session = zenoh.open(session_config(connect=[endpoint], security=security))
            try:
                deadline = time.monotonic() + 3.0
                while not list(session.info.peers_zid()) and time.monotonic() < deadline:
                    time.sleep(0.05)
                assert bool(list(session.info.peers_zid())) is linked
            finally:
                session.close()
    finally:
        peer.kill()
        peer.wait()
