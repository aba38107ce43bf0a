"""Another robot's finding is information for this robot's planner, never its own ``blocked(env)``."""

from __future__ import annotations

from mbd.robot.planning.msl import BLOCKED_HOLD, MslGrounding


def test_a_peers_blocked_env_finding_is_noted_but_does_not_block_this_robot() -> None:
    grounding = MslGrounding()
    assert grounding.note_peer_finding("r1", [["env"]], 10.0)
    assert grounding.peers_blocked(10.5) == ["r1"]
    assert grounding.observe(10.5)["blocked(env)"] is False
    assert grounding.peers_blocked(10.0 + BLOCKED_HOLD + 0.1) == []


def test_a_peers_finding_without_the_environment_is_not_noted() -> None:
    grounding = MslGrounding()
    assert not grounding.note_peer_finding("r1", [["WM"], ["MO"]], 1.0)
    assert grounding.peers_blocked(1.0) == []


def test_this_robots_own_finding_still_blocks_it() -> None:
    grounding = MslGrounding()
    grounding.note_peer_finding("r3", [["env"]], 1.0)
    assert grounding.note_finding([["env"]], 1.0)
    assert grounding.observe(1.5)["blocked(env)"] is True
    assert grounding.peers_blocked(1.5) == ["r3"]
