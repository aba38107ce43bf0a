"""Restart windows (OTP intensity and period) with a fake clock, and budgets across a supervisor restart."""

from __future__ import annotations

import time

from mbd.repair import Budget, RepairExecutor, RepairHistory, RepairPolicy, RestartWindow


def test_window_allows_restarts_up_to_the_budget_then_refuses():
    window = RestartWindow(Budget(2, 10.0))
    assert window.allows(0.0)
    window.charge(0.0)
    window.charge(1.0)
    assert not window.allows(5.0)
    assert window.count(9.9) == 2


def test_restarts_older_than_the_window_stop_counting():
    window = RestartWindow(Budget(2, 10.0))
    window.charge(0.0)
    window.charge(4.0)
    assert not window.allows(9.0)
    assert window.allows(10.0)  # the restart at 0 left the window [0+, 10]
    assert window.count(14.0) == 0


def test_zero_restarts_never_allows_one():
    assert not RestartWindow(Budget(0, 1.0)).allows(0.0)


class _NoProcesses:
    def components(self):
        return ()


def test_a_restarted_supervisor_counts_the_repairs_its_history_shows(tmp_path):
    path = tmp_path / "history.json"
    history = RepairHistory(path)
    now, wall = time.monotonic(), time.time()
    history.record(["MO"], now - 5.0, "repaired", wall=wall - 5.0)
    history.record(["MO"], now - 1.0, "repaired", wall=wall - 1.0)
    history.record(["MO"], now - 100.0, "repaired", wall=wall - 100.0)  # outside the window
    policy = RepairPolicy(stack_budget=Budget(3, 60.0), budgets={"MO": Budget(2, 60.0, "MO")})
    executor = RepairExecutor(_NoProcesses(), policy, RepairHistory(path))  # type: ignore[arg-type]
    window = executor._window("MO")
    assert window is not None and not window.allows(time.monotonic())
    assert executor._stack is not None and executor._stack.count(time.monotonic()) == 2


def test_history_stamped_by_another_clock_does_not_count(tmp_path):
    path = tmp_path / "history.json"
    RepairHistory(path).record(["MO"], 3.0, "repaired")  # a fake clock's time
    policy = RepairPolicy(budgets={"MO": Budget(1, 60.0, "MO")})
    executor = RepairExecutor(_NoProcesses(), policy, RepairHistory(path), clock=lambda: 10.0)  # type: ignore[arg-type]
    window = executor._window("MO")
    assert window is not None and window.allows(10.0)
