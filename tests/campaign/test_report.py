"""The campaign report's rows name the hardware actions and findings of each episode."""

from __future__ import annotations

from rich.console import Console

from mbd.events import Action, Finding, Repair
from mbd.robot.campaign.report import episode_actions, episode_findings, print_summary


def test_an_episode_lists_its_encoder_reset_and_its_finding_and_nothing_outside_it() -> None:
    events = [
        Action(5.0, "w", "reset-encoders", "done"),  # an earlier episode's
        Action(11.0, "w", "reset-encoders", "done"),
        Repair(11.1, "a", "repaired"),
        Finding(12.0, (("env",),)),
        Action(30.0, "w", "reset-encoders", "failed"),  # a later one's
    ]
    assert episode_actions(events, 10.0, 20.0) == ["reset-encoders w: done"]
    assert episode_findings(events, 10.0, 20.0) == [[["env"]]]
    assert (
        episode_actions(events, 25.0, 31.0) == ["reset-encoders w: failed"]
        and episode_findings(events, 25.0, 31.0) == []
    )


def test_the_table_shows_the_action_where_a_restart_would_be() -> None:
    console = Console(record=True, width=120)
    row = {
        "episode": 1,
        "mode": "single",
        "kind": "encoder-hang",
        "target": "w",
        "diagnosis": [["w"]],
        "restarted": [],
        "actions": ["reset-encoders w: done"],
        "findings": [],
        "recovered": True,
        "seconds": 1.2,
    }
    report = {
        "rows": [row],
        "median_seconds": 1.2,
        "p95_seconds": 1.2,
        "faults": 1,
        "recovered": 1,
        "wrong_restarts": 0,
        "overlapping_repairs": 0,
        "lost_history": 0,
        "details": {},
    }
    print_summary(report, console)
    assert "reset-encoders w" in console.export_text()
