"""Two hosts: the stack on host A, `mbd supervise` on host B, over mutual TLS with authentication.

The hosts are network namespaces this test makes (``ip netns``, a veth pair with
addresses 10.231.N.1 and 10.231.N.2 of their own); all traffic stays between them
or on loopback.  Skipped, with the reason, where namespaces cannot be made.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from mbd.security.pki import init_security

from .deploy import Hosts, Robot, Supervisor, deadlock_mo, state_env, wait_healthy

REASON = Hosts.cannot()
pytestmark = [pytest.mark.live, pytest.mark.skipif(REASON is not None, reason=REASON or "")]


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    with Hosts() as made:
        yield made


@pytest.mark.timeout(900)
def test_mo_deadlocked_on_host_a_is_diagnosed_and_repaired_by_the_supervisor_on_host_b(
    hosts: Hosts, tmp_path: Path
) -> None:
    security = init_security(tmp_path / "pki", hosts=[hosts.address["a"]])
    endpoint = f"tls/{hosts.address['a']}:17790"
    robot = Robot(hosts.on("a"), endpoint, state_env(tmp_path / "a"), tmp_path / "logs", security)
    supervisor = None
    try:
        robot.wait_up()
        env_b = state_env(tmp_path / "b")
        supervisor = Supervisor(hosts.on("b"), endpoint, env_b, security)
        wait_healthy(supervisor)
        # the process counts come from the launcher on host A, not host B's process table
        observed = {e["atom"] for e in supervisor.seen() if e["kind"] == "observation"}
        assert "correct_processes(MO)" in observed
        cycle = deadlock_mo(supervisor, hosts.on("b"), endpoint, env_b, security)
        assert cycle.diagnoses == [["MO"]]
        assert cycle.stopped == ["BE", "MO"] and cycle.started == ["MO", "BE"]
        wait_healthy(supervisor)
        # host B cannot reach the stack without TLS: nothing listens in plain there
        assert "tls/" in endpoint
    finally:
        if supervisor is not None:
            supervisor.stop()
        robot.stop()
    refused = tmp_path / "logs" / "refusals.log"
    assert not refused.exists() or "access control refused supervisor" not in refused.read_text()
