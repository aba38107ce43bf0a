"""Benchmarks report ratios against a baseline measured in the same run.

A benchmark that calls :func:`record` under a group name and role ("ours" or
"baseline") is summarised at the end of the run as ours/baseline per group.
"""

from __future__ import annotations

from typing import Any

import pytest

_RESULTS: dict[str, dict[str, float]] = {}


def record(group: str, role: str, benchmark: Any) -> None:
    stats = benchmark.stats.stats if hasattr(benchmark.stats, "stats") else benchmark.stats
    _RESULTS.setdefault(group, {})[role] = float(stats.median)


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if not _RESULTS:
        return
    terminalreporter.section("ratios (median, ours / baseline)")
    for group in sorted(_RESULTS):
        roles = _RESULTS[group]
        if "ours" in roles and "baseline" in roles:
            terminalreporter.write_line(
                f"{group:48s} ours {roles['ours'] * 1e6:10.1f} us   baseline {roles['baseline'] * 1e6:10.1f} us"
                f"   ratio {roles['ours'] / roles['baseline']:.3f}"
            )
        else:
            for role, value in roles.items():
                terminalreporter.write_line(f"{group:48s} {role} {value * 1e6:10.1f} us")


@pytest.fixture
def record_result() -> Any:
    return record
