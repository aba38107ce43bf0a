"""Executing the delivery plan (seed Sections 4.2-4.4): invariants, kernels, skipping, replanning."""

from __future__ import annotations

from mbd.robot.planning.conditions import Condition
from mbd.robot.planning.executor import Agent, Outcome, PlanExecution, PlanningProblem
from mbd.robot.planning.search import find_plan

from .delivery_world import INVARIANT, SPECS, Clock, DeliveryWorld, delivery_task


def _execution(world: DeliveryWorld, kernels: bool = True) -> PlanExecution:
    task = delivery_task()
    return PlanExecution(
        find_plan(task),
        task.goal,
        Condition(INVARIANT),
        SPECS,
        world,
        {a: True for a in task.init},
        use_kernels=kernels,
    )


def _run(execution: PlanExecution, world: DeliveryWorld, clock: Clock, events=None, limit: int = 200) -> Outcome:
    events = events or {}
    outcome = Outcome.RUNNING
    for tick in range(limit):
        if tick in events:
            events[tick](world)
        outcome = execution.tick(clock.advance(), world.observe(clock.now))
        if outcome is not Outcome.RUNNING:
            return outcome
    return outcome


def test_the_plan_succeeds_when_nothing_happens() -> None:
    world, clock = DeliveryWorld(), Clock()
    execution = _execution(world)
    assert _run(execution, world, clock) is Outcome.SUCCEEDED
    assert world.letter == "room_d"
    assert world.started == [
        "move(room_c, room_a)",
        "pickup(room_a, letter)",
        "move(room_a, room_d)",
        "release(room_d, letter)",
    ]
    assert execution.belief["isat(letter,room_d)"]


def test_door_to_a_closes_before_the_pickup_aborts_at_once() -> None:
    world, clock = DeliveryWorld(), Clock()
    execution = _execution(world)
    outcome = _run(execution, world, clock, {1: lambda w: w.open_doors.discard("room_a")})
    assert outcome is Outcome.ABORTED
    assert "invariant" in execution.reason
    assert world.started == ["move(room_c, room_a)"]  # aborted during the first move, not at pickup
    assert world.halts == 1


def test_door_to_a_closes_after_the_pickup_does_not_abort() -> None:
    world, clock = DeliveryWorld(), Clock()
    execution = _execution(world)

    def close_a_once_held(w: DeliveryWorld) -> None:
        assert w.letter is None, "the letter should be held by now"
        w.open_doors.discard("room_a")

    outcome = _run(execution, world, clock, {8: close_a_once_held})
    assert outcome is Outcome.SUCCEEDED
    assert world.letter == "room_d"


def test_door_to_d_closes_aborts_early_while_precondition_checking_alone_waits() -> None:
    # Figure 4.4: the invariant sees the closed door during action (1); without
    # invariant the plan would only fail at the precondition of action (3).
    world, clock = DeliveryWorld(), Clock()
    execution = _execution(world)
    assert _run(execution, world, clock, {1: lambda w: w.open_doors.discard("room_d")}) is Outcome.ABORTED
    assert world.started == ["move(room_c, room_a)"]
    task = delivery_task()
    world2, clock2 = DeliveryWorld(), Clock()
    plain = PlanExecution(
        find_plan(task), task.goal, None, SPECS, world2, {a: True for a in task.init}, use_kernels=False
    )
    assert _run(plain, world2, clock2, {1: lambda w: w.open_doors.discard("room_d")}) is Outcome.FAILED
    assert world2.started == ["move(room_c, room_a)", "pickup(room_a, letter)"]
    assert "accessible(room_d)" in plain.reason


def test_a_later_kernel_that_holds_by_chance_skips_actions() -> None:
    # Somebody carries the robot to room A before it starts: K2 holds, move(C, A) is skipped.
    world, clock = DeliveryWorld(robot="room_a"), Clock()
    execution = _execution(world)
    assert _run(execution, world, clock) is Outcome.SUCCEEDED
    assert execution.skipped == ["move(room_c, room_a)"]
    assert world.started[0] == "pickup(room_a, letter)"


def test_the_goal_holding_by_chance_ends_the_plan_at_once() -> None:
    world, clock = DeliveryWorld(letter="room_d"), Clock()
    execution = _execution(world)
    assert _run(execution, world, clock) is Outcome.SUCCEEDED
    assert world.started == [] and len(execution.skipped) == 4


def test_a_kernel_that_fails_stops_for_replanning_and_the_loop_replans() -> None:
    # The letter slips out of the gripper in room A while the robot moves to D: K4
    # (at(room_d) and hold(letter)) fails; the invariant still holds (A is open).
    world, clock = DeliveryWorld(), Clock()
    task = delivery_task()
    kb = [PlanningProblem("deliver", goal="isat(letter,room_d)", invariant=INVARIANT)]
    agent = Agent(task, kb, SPECS, world, world, clock)

    def drop(w: DeliveryWorld) -> None:
        assert w.letter is None
        w.letter = "room_a"

    for tick in range(200):
        if tick == 8:
            drop(world)
        clock.advance()
        agent.tick()
        if len(agent.records()) >= 2:
            break
    records = agent.records()
    assert records[0].outcome is Outcome.REPLAN
    assert "K4" in records[0].reason  # at(room_d) and hold(letter), checked before release
    assert records[1].outcome is Outcome.SUCCEEDED
    assert records[1].plan == (
        "move(room_d, room_a)",
        "pickup(room_a, letter)",
        "move(room_a, room_d)",
        "release(room_d, letter)",
    )
    assert world.letter == "room_d"


def test_durative_precondition_is_checked_once_at_the_start_only() -> None:
    # move(C, A) needs not at(room_a) at its start; while it runs only its effect is watched.
    world, clock = DeliveryWorld(move_ticks=2), Clock()
    execution = _execution(world, kernels=False)
    assert _run(execution, world, clock) is Outcome.SUCCEEDED


def test_a_discrete_action_lasts_its_duration_then_its_effect_is_believed() -> None:
    world = DeliveryWorld(robot="room_a")
    task = delivery_task()
    pickup = task.action("pickup(room_a, letter)")
    execution = PlanExecution(
        [pickup],
        [*pickup.eff],
        None,
        SPECS,
        world,
        {"at(room_a)": True, "isat(letter,room_a)": True},
        use_kernels=False,
    )
    blind = {"at(room_a)": True}  # no observation of the letter at all
    assert execution.tick(0.0, blind) is Outcome.RUNNING
    assert execution.tick(0.5, blind) is Outcome.RUNNING
    assert execution.tick(1.0, blind) is Outcome.SUCCEEDED  # exec: eff(a) joins the belief
    assert execution.belief["hold(letter)"]
