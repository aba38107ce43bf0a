"""When the event log shows a fault handled: per kind, on hand-built logs."""

from __future__ import annotations

from mbd.supervision.events import Action, Finding, Repair, Started
from robot.campaign.draw import Fault
from robot.campaign.run import Injection, handled_by


def test_a_software_fault_is_handled_by_a_later_repair_that_started_its_component() -> None:
    killed = Injection(Fault("kill", "MO"), 10.0)
    assert handled_by(killed, [Repair(9.0, "a", "repaired", ("MO",), ("MO",))]) is None  # before the fault
    assert handled_by(killed, [Repair(12.0, "b", "failed", ("MO",), ())]) is None
    assert handled_by(killed, [Repair(12.0, "c", "repaired", ("WM",), ("WM",))]) is None
    done = Repair(13.0, "d", "repaired", ("CAN", "MO"), ("CAN", "MO"))
    assert handled_by(killed, [done]) == done
    resumed = Repair(14.0, "e", "completed", (), ("MO",))
    assert handled_by(killed, [resumed]) == resumed


def test_a_hung_encoder_is_handled_by_its_reset_and_an_obstacle_by_the_finding() -> None:
    hung = Injection(Fault("encoder-hang", "w"), 10.0)
    assert handled_by(hung, [Action(11.0, "w", "reset-encoders", "failed")]) is None
    assert handled_by(hung, [Action(11.0, "w", "reset-encoders", "done")]) is not None
    blocked = Injection(Fault("blocked", "env"), 10.0)
    assert handled_by(blocked, [Finding(11.0, (("w",),))]) is None
    assert handled_by(blocked, [Finding(11.0, (("env",),))]) is not None


def test_the_supervisors_death_is_handled_by_a_new_supervisors_start() -> None:
    death = Injection(Fault("supervisor", "supervisor"), 10.0, old_pid=100)
    assert handled_by(death, [Started(9.0, pid=100), Started(10.5, pid=100)]) is None
    assert handled_by(death, [Started(11.0, pid=101)]) is not None
