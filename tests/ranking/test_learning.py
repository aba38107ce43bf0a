"""Priors learnt from the repair history: cured components become more likely."""

from __future__ import annotations

from pathlib import Path

import pytest

from mbd.ranking.learning import MAX_LEARNT, cure_credits, learnt_priors
from mbd.repair.history import RepairHistory


def test_a_repair_that_cured_an_episode_credits_its_restart_set(tmp_path: Path) -> None:
    history = RepairHistory(tmp_path / "h.jsonl")
    history.record(["MO", "BE"], 1.0, "repaired")
    history.mark_recovered(2.0)
    history.record(["WM"], 3.0, "failed")
    history.record(["MO"], 4.0, "repaired")
    history.mark_recovered(5.0)
    history.record(["LASER"], 6.0, "repaired")  # repaired but never confirmed healthy: no cure
    credits = cure_credits(history.entries)
    assert credits == {"MO": 1.5, "BE": 0.5}
    priors = learnt_priors({"MO": 0.01, "BE": 0.01, "WM": 0.01, "LASER": 0.01}, history.entries)
    odds = 0.01 / 0.99
    assert priors["MO"] == pytest.approx(odds * 2.5 / (1 + odds * 2.5))
    assert priors["BE"] == pytest.approx(odds * 1.5 / (1 + odds * 1.5))
    assert priors["WM"] == priors["LASER"] == 0.01


def test_a_failed_last_attempt_cures_nothing(tmp_path: Path) -> None:
    history = RepairHistory(tmp_path / "h.jsonl")
    history.record(["MO"], 1.0, "failed")
    history.mark_recovered(2.0)
    assert cure_credits(history.entries) == {}


def test_learnt_priors_are_capped(tmp_path: Path) -> None:
    history = RepairHistory(tmp_path / "h.jsonl")
    for k in range(40):
        history.record(["MO"], 2.0 * k, "repaired")
        history.mark_recovered(2.0 * k + 1)
    assert learnt_priors({"MO": 0.2}, history.entries)["MO"] == MAX_LEARNT
