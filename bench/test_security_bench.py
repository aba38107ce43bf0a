"""The cost of security on the supervisor, and two hosts against one, in one run.

``pytest bench/test_security_bench.py --benchmark-only -s`` runs three deployments
one after the other and prints them side by side:

- ``one host, tcp``: the stack and ``mbd supervise`` on one host, plain TCP on
  loopback with the stack's own credentials (user/password and access control,
  no TLS): the baseline;
- ``one host, tls``: the same over mutual TLS (``mbd security init``);
- ``two hosts, tls``: the stack on host A, the supervisor on host B (network
  namespaces joined by a veth pair), mutual TLS.

For each: the supervisor's CPU (percent of one core) and RSS on the idle stack
over :data:`IDLE` seconds, then :data:`CYCLES` deadlocks of MO, each timed from
the fault to the supervisor's recovery (fault-to-healthy) and from the diagnosis
to the repair done (diagnosis-to-repaired).  Where namespaces cannot be made the
first two run on this host and the third is left out.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path
from typing import Any, Sequence

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mbd.security.pki import init_security  # noqa: E402
from tests.security.deploy import (  # noqa: E402
    Cycle,
    Hosts,
    Robot,
    Supervisor,
    deadlock_mo,
    state_env,
    supervisor_usage,
    wait_healthy,
)

IDLE = 15.0
CYCLES = 2


def run_case(
    stack_on: Sequence[str], supervisor_on: Sequence[str], endpoint: str, security: Path | None, folder: Path
) -> dict[str, Any]:
    robot = Robot(stack_on, endpoint, state_env(folder / "a"), folder / "logs", security)
    supervisor = None
    try:
        robot.wait_up()
        env = state_env(folder / "b") if security is not None else state_env(folder / "a")
        supervisor = Supervisor(supervisor_on, endpoint, env, security)
        wait_healthy(supervisor)
        usage = supervisor_usage(supervisor, IDLE)
        cycles: list[Cycle] = []
        for _ in range(CYCLES):
            cycles.append(deadlock_mo(supervisor, supervisor_on, endpoint, env, security))
            wait_healthy(supervisor)
    finally:
        if supervisor is not None:
            supervisor.stop()
        robot.stop()
    return {
        **usage,
        "fault_to_healthy": [round(c.fault_to_healthy, 2) for c in cycles],
        "diagnosis_to_repaired": [round(c.diagnosis_to_repaired, 2) for c in cycles],
        "diagnoses": [c.diagnoses for c in cycles],
    }


@pytest.mark.timeout(3000)
def test_security_cost_side_by_side(benchmark: Any, tmp_path: Path) -> None:
    reason = Hosts.cannot()
    results: dict[str, dict[str, Any]] = {}

    def measure() -> None:
        if reason is None:
            with Hosts() as hosts:
                security = init_security(tmp_path / "pki", hosts=[hosts.address["a"]])
                a, b = hosts.on("a"), hosts.on("b")
                results["one host, tcp"] = run_case(a, a, "tcp/127.0.0.1:17791", None, tmp_path / "tcp")
                results["one host, tls"] = run_case(a, a, "tls/127.0.0.1:17792", security, tmp_path / "tls")
                results["two hosts, tls"] = run_case(
                    a, b, f"tls/{hosts.address['a']}:17793", security, tmp_path / "two"
                )
        else:
            security = init_security(tmp_path / "pki")
            results["one host, tcp"] = run_case([], [], "tcp/127.0.0.1:17791", None, tmp_path / "tcp")
            results["one host, tls"] = run_case([], [], "tls/127.0.0.1:17792", security, tmp_path / "tls")

    benchmark.pedantic(measure, rounds=1, iterations=1)
    benchmark.extra_info.update(results)
    print(f"\n{'deployment':16} {'CPU %':>6} {'RSS MiB':>8} {'fault-to-healthy s':>20} {'diagnosis-to-repaired s':>24}")
    for name, row in results.items():
        print(
            f"{name:16} {row['cpu_percent']:6.2f} {row['rss_mb']:8.1f} "
            f"{statistics.median(row['fault_to_healthy']):8.2f} {str(row['fault_to_healthy']):>11} "
            f"{statistics.median(row['diagnosis_to_repaired']):8.2f} {str(row['diagnosis_to_repaired']):>15}"
        )
    base = statistics.median(results["one host, tcp"]["fault_to_healthy"])
    for name, row in results.items():
        print(f"{name}: fault-to-healthy {statistics.median(row['fault_to_healthy']) / base:.2f} x one host, tcp")
    if reason is not None:
        print(f"two hosts left out: {reason}")
    for row in results.values():
        assert all(d == [["MO"]] for d in row["diagnoses"])
