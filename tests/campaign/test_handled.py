"""When the event log shows a fault handled: per kind, on hand-built logs."""

from __future__ import annotations

from mbd.events import Action, Finding, Repair, Started
from mbd.robot.campaign.draw import Fault
from mbd.robot.campaign.run import Injection, handled_by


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


def test_a_recovered_event_counts_by_its_place_in_the_log_not_by_its_stamp() -> None:
    from mbd.events import Recovered
    from mbd.robot.campaign.run import recovery_after

    killed = [Injection(Fault("kill", "CAN"), 10.0)]
    repair = Repair(20.0, "a", "repaired", ("CAN",), ("CAN",), (), 11.0, 20.0)
    early = Recovered(18.5)  # the picture that agreed came while the last start was awaited
    assert recovery_after(killed, [repair, early]) is early
    assert recovery_after(killed, [early, repair]) is None  # a recovery before the repair is another's
    blocked = [Injection(Fault("blocked", "env"), 10.0, cleared_at=15.0)]
    finding = Finding(12.0, (("env",),))
    assert recovery_after(blocked, [finding, Recovered(14.0)]) is None  # before the obstacle was taken away
    assert recovery_after(blocked, [finding, Recovered(14.0), Recovered(16.0)]).at == 16.0  # type: ignore[union-attr]
