"""``mbd observe`` and ``mbd supervise`` when nothing arrives: one line naming the endpoint
and the likely cause, exit status 4, never a silent "false".

Against a real plain Zenoh peer (no mbd, no credentials) publishing every 20 ms, against
nothing listening, and against the secured stack's router given wrong credentials.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Iterator

import pytest

from mbd.observers.session import free_port
from mbd.security import default_credentials

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

PLAIN_PEER = str(Path(__file__).with_name("plain_peer.py"))
MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]

MODEL = """<model name="tick" format="1">
  <component name="ticker"><output connection="tick"/></component>
  <connection name="tick" kind="event" key="{key}"/>
  <observer kind="periodic" connection="tick" period-ms="100" grace-ms="300"/>
  {launch}
</model>
"""


def write_model(folder: Path, key: str, launch: str = "") -> Path:
    path = folder / f"{key.replace('/', '_')}.xml"
    path.write_text(MODEL.format(key=key, launch=launch))
    return path


def mbd(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MBD, *args], capture_output=True, text=True, timeout=120, env=env)


@pytest.fixture
def plain_peer() -> Iterator[str]:
    """A third-party Zenoh peer publishing ``plain/tick`` every 20 ms, no authentication."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    peer = subprocess.Popen(
        [sys.executable, PLAIN_PEER, endpoint, "plain/tick", "20"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert peer.stdout is not None and peer.stdout.readline().strip() == "ready"
        yield endpoint
    finally:
        peer.kill()
        peer.wait()


@pytest.fixture
def private_state(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """The children's environment: their own credentials, no security file in force."""
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    monkeypatch.delenv("MBD_SECURITY", raising=False)
    return dict(os.environ)


def test_observe_a_plain_peer_with_security_none_sees_it_alive(
    tmp_path: Path, plain_peer: str, private_state: dict[str, str]
) -> None:
    model = write_model(tmp_path, "plain/tick")
    result = mbd(
        "observe", str(model), "--connect", plain_peer, "--security", "none", "--duration", "2", env=private_state
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[1:] == ["correct(tick)", "true"]
    assert result.stderr == ""


def test_observe_a_plain_peer_with_credentials_says_authentication_refused(
    tmp_path: Path, plain_peer: str, private_state: dict[str, str]
) -> None:
    model = write_model(tmp_path, "plain/tick")
    result = mbd("observe", str(model), "--connect", plain_peer, "--duration", "5", env=private_state)
    assert result.returncode == 4
    assert result.stdout == ""
    assert result.stderr.splitlines() == [
        f"{plain_peer}: authentication refused (something listens there and refused our credentials;"
        " a system that does not authenticate needs --security none)"
    ]


def test_observe_keys_nobody_publishes_names_the_keys_tried(
    tmp_path: Path, plain_peer: str, private_state: dict[str, str]
) -> None:
    model = write_model(tmp_path, "plain/tock")
    result = mbd(
        "observe", str(model), "--connect", plain_peer, "--security", "none", "--duration", "10", env=private_state
    )
    assert result.returncode == 4
    assert result.stderr.splitlines() == [
        f"{plain_peer}: connected but no key matched: no sample arrived on plain/tock"
    ]


def test_observe_nothing_listening_says_so(tmp_path: Path, private_state: dict[str, str]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    model = write_model(tmp_path, "plain/tick")
    for security in (["--security", "none"], []):
        result = mbd("observe", str(model), "--connect", endpoint, *security, "--duration", "5", env=private_state)
        assert result.returncode == 4
        assert result.stderr.splitlines() == [
            f"{endpoint}: nothing listening (no Zenoh router or peer accepts connections there)"
        ]


def test_the_secured_router_refuses_wrong_credentials_and_observe_says_so(
    tmp_path: Path, private_state: dict[str, str]
) -> None:
    from mbd.robot.transport import open_router

    security = default_credentials(tmp_path / "stack" / "credentials.toml")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_router(endpoint, security)
    try:
        wrong = tmp_path / "wrong.toml"
        wrong.write_text(
            '[identity.observer]\npassword = "not-the-password"\n\n[identity.supervisor]\npassword = "nope"\n'
        )
        wrong.chmod(0o600)  # a file with passwords is read only when others may not
        model = write_model(tmp_path, "robot/motion/delta")
        observed = mbd(
            "observe", str(model), "--connect", endpoint, "--security", str(wrong), "--duration", "5", env=private_state
        )
        assert observed.returncode == 4
        assert observed.stderr.splitlines() == [
            f"{endpoint}: authentication refused (something listens there and refused our credentials;"
            " a system that does not authenticate needs --security none)"
        ]
        supervised = mbd(
            "supervise",
            str(model),
            "--connect",
            endpoint,
            "--security",
            str(wrong),
            "--duration",
            "5",
            "--history",
            str(tmp_path / "h.json"),
            env=private_state,
        )
        assert supervised.returncode == 4
        assert supervised.stderr.splitlines() == [
            f"no stack answers on {endpoint}: authentication refused (something listens there and refused our"
            " credentials; a system that does not authenticate needs --security none)"
        ]
        none = mbd(
            "observe", str(model), "--connect", endpoint, "--security", "none", "--duration", "5", env=private_state
        )
        assert none.returncode == 4
        assert none.stderr.splitlines() == [
            f"{endpoint}: authentication refused (something listens there and refused a session without"
            " credentials: give its security file instead of --security none)"
        ]
    finally:
        router.close()


def test_supervise_at_start_says_nothing_arrived_on_the_keys_it_watches(
    tmp_path: Path, plain_peer: str, private_state: dict[str, str]
) -> None:
    launch = """<launch component="ticker" command="python -c 'import signal; signal.pause()'" ready="alive:0.1"/>"""
    model = write_model(tmp_path, "plain/tock", launch)
    result = mbd(
        "supervise",
        str(model),
        "--launch",
        "--connect",
        plain_peer,
        "--security",
        "none",
        "--duration",
        "10",
        "--history",
        str(tmp_path / "h.json"),
        env=private_state,
    )
    assert result.returncode == 4, result.stderr
    assert result.stderr.splitlines() == [
        f"{plain_peer}: connected but no key matched: no sample arrived on plain/tock"
    ]
    nothing = f"tcp/127.0.0.1:{free_port()}"
    result = mbd(
        "supervise",
        str(model),
        "--connect",
        nothing,
        "--security",
        "none",
        "--duration",
        "10",
        "--history",
        str(tmp_path / "h.json"),
        env=private_state,
    )
    assert result.returncode == 4
    assert result.stderr.splitlines() == [
        f"no stack answers on {nothing}: nothing listening (no Zenoh router or peer accepts connections there)"
    ]


def test_observe_of_probe_observers_only_needs_no_zenoh_endpoint(tmp_path: Path, private_state: dict[str, str]) -> None:
    import socket

    listener = socket.create_server(("127.0.0.1", 0))
    try:
        model = tmp_path / "probe.xml"
        model.write_text(
            '<model name="probe" format="1">\n'
            '  <component name="store"><output connection="db"/></component>\n'
            '  <connection name="db"/>\n'
            f'  <observer kind="tcp" connection="db" address="127.0.0.1:{listener.getsockname()[1]}" period-ms="100"/>\n'
            "</model>\n"
        )
        nothing = f"tcp/127.0.0.1:{free_port()}"  # no Zenoh anywhere: nothing is asked of it
        result = mbd("observe", str(model), "--connect", nothing, "--duration", "2", env=private_state)
    finally:
        listener.close()
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[1:] == ["correct(db)", "true"]
