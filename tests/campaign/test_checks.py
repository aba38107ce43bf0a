"""The campaign's checks on hand-built event logs, histories and process-table restarts."""

from __future__ import annotations

import networkx as nx
from hypothesis import given, settings
from hypothesis import strategies as st

from mbd.events import Repair, RepairStarted, Started
from mbd.models.reader import load_model
from mbd.repair.history import HistoryEntry
from mbd.robot.campaign.checks import (
    lost_history,
    overlapping_repairs,
    percentile,
    repair_intervals,
    strong_closure,
    summary_seconds,
    wrong_restarts,
)
from mbd.robot.launcher.stack import DEFAULT_MODEL
from tests.budget import examples

MODEL = load_model(DEFAULT_MODEL)
CLOSURE = strong_closure(MODEL)


def repair(attempt: str, start: float, end: float, started=("MO",)):
    return [
        RepairStarted(start, attempt, tuple(started), tuple(started)),
        Repair(end, attempt, "repaired", tuple(started), tuple(started), (), start, end),
    ]


def begin(attempt: str, wall: float, restart=("MO",)) -> HistoryEntry:
    return HistoryEntry(
        "begin", wall, tuple(restart), wall=wall, attempt=attempt, stop_order=tuple(restart), start_order=tuple(restart)
    )


def ended(attempt: str, wall: float, restart=("MO",)) -> HistoryEntry:
    return HistoryEntry(
        "attempt",
        wall,
        tuple(restart),
        "repaired",
        wall=wall,
        attempt=attempt,
        stopped=tuple(restart),
        started=tuple(restart),
    )


# -- overlapping repairs ------------------------------------------------------------------


def test_repairs_one_after_another_do_not_overlap() -> None:
    events = repair("a", 10, 12) + repair("b", 12, 15) + repair("c", 20, 21)
    assert overlapping_repairs(events) == []


def test_a_repair_begun_before_another_ended_overlaps_it() -> None:
    events = repair("a", 10, 14)[:1] + repair("b", 12, 13) + repair("a", 10, 14)[1:]
    assert overlapping_repairs(events) == [("a", "b")]


def test_an_interrupted_repair_completed_by_the_next_supervisor_is_one_interval() -> None:
    events = [
        RepairStarted(10.0, "a", ("MO", "BE"), ("MO", "BE")),
        Started(11.0, pid=2),  # the first supervisor was killed; its successor resumes attempt a
        RepairStarted(12.0, "a", (), ("MO", "BE")),
        Repair(14.0, "a", "completed", (), ("MO", "BE"), (), 12.0, 14.0),
        *repair("b", 20, 22),
    ]
    intervals = repair_intervals(events)
    assert [(i.attempt, i.start, i.end, i.ended) for i in intervals] == [
        ("a", 10.0, 14.0, True),
        ("b", 20.0, 22.0, True),
    ]
    assert overlapping_repairs(events) == []


def test_an_attempt_never_ended_runs_to_the_next_supervisor_and_overlaps_what_begins_before_it() -> None:
    events = [
        RepairStarted(10.0, "a", ("MO",), ("MO",)),
        *repair("b", 11, 12),
        Started(13.0, pid=2),
        *repair("c", 14, 15),
    ]
    assert overlapping_repairs(events) == [("a", "b")]
    assert repair_intervals(events)[0].end == 13.0


@settings(max_examples=examples(100), deadline=None)
@given(st.lists(st.tuples(st.integers(0, 100), st.integers(1, 10)), min_size=0, max_size=8))
def test_overlaps_agree_with_a_pairwise_brute_force(spans: list[tuple[int, int]]) -> None:
    events = []
    for n, (start, length) in enumerate(spans):
        events += repair(f"r{n}", float(start), float(start + length))
    events.sort(key=lambda e: e.at)
    expected = {
        frozenset((f"r{i}", f"r{j}"))
        for i, (a, la) in enumerate(spans)
        for j, (b, lb) in enumerate(spans)
        if i < j and a < b + lb and b < a + la
    }
    assert {frozenset(p) for p in overlapping_repairs(events)} == expected


# -- wrong restarts ----------------------------------------------------------------------


def test_the_strong_closure_agrees_with_a_breadth_first_search_of_the_strong_dependencies() -> None:
    strong = {(d.on, d.component) for d in MODEL.dependencies if d.strength == "strong"}
    for component in CLOSURE:
        seen, todo = {component}, [component]
        while todo:
            here = todo.pop()
            for on, dependent in strong:
                if on == here and dependent not in seen:
                    seen.add(dependent)
                    todo.append(dependent)
        assert CLOSURE[component] == frozenset(seen), component
    assert CLOSURE["CAN"] == {"CAN", "MO", "SO", "KI", "BE"}
    assert nx.is_directed_acyclic_graph(nx.DiGraph([(a, b) for a, b in strong]))


def test_restarting_what_strongly_depends_on_a_faulty_component_is_not_wrong() -> None:
    assert wrong_restarts({"CAN", "MO", "SO", "KI", "BE"}, ["CAN"], CLOSURE) == []
    assert wrong_restarts({"LASER", "GL", "BE"}, ["LASER"], CLOSURE) == []
    assert wrong_restarts({"MO", "BE", "WM"}, ["MO", "WM"], CLOSURE) == []


def test_restarting_a_weak_dependent_or_a_bystander_is_wrong() -> None:
    assert wrong_restarts({"WM", "BE"}, ["WM"], CLOSURE) == ["BE"]  # BE depends on WM only weakly
    assert wrong_restarts({"MO", "BE", "OT"}, ["MO"], CLOSURE) == ["OT"]
    assert wrong_restarts({"WM"}, [], CLOSURE) == ["WM"]  # the supervisor's death restarts nothing
    assert wrong_restarts({"CAN"}, ["MO"], CLOSURE) == ["CAN"]  # what MO depends on is not MO's to restart


# -- lost history --------------------------------------------------------------------------


def test_repairs_in_the_log_and_in_the_history_lose_nothing() -> None:
    events = repair("a", 10, 12) + repair("b", 20, 22)
    history = [begin("a", 10), ended("a", 12), begin("b", 20), ended("b", 22)]
    assert lost_history(events, history, [(9.0, 13.0, frozenset({"MO"}))]) == []


def test_a_repair_in_the_log_without_its_history_lines_is_lost() -> None:
    events = repair("a", 10, 12) + repair("b", 20, 22)
    lost = lost_history(events, [begin("a", 10), ended("a", 12), begin("b", 20)])
    assert len(lost) == 1 and "repair b ended repaired" in lost[0]
    lost = lost_history(events, [begin("a", 10), ended("a", 12)])
    assert len(lost) == 2 and "repair b started" in lost[0]


def test_a_restart_the_process_table_saw_without_an_attempt_in_the_history_is_lost() -> None:
    history = [begin("a", 10, ("MO", "BE")), ended("a", 12, ("MO", "BE"))]
    assert lost_history([], history, [(9.0, 13.0, frozenset({"MO", "BE"}))]) == []
    lost = lost_history([], history, [(9.0, 13.0, frozenset({"MO", "WM"}))])
    assert lost == ["WM restarted between 9.000 and 13.000: no attempt in the history restarts it"]
    lost = lost_history([], history, [(30.0, 40.0, frozenset({"MO"}))])  # the attempt is another episode's
    assert len(lost) == 1 and lost[0].startswith("MO restarted")


def test_the_figures_of_time_to_healthy() -> None:
    assert summary_seconds([]) == (None, None)
    assert summary_seconds([3.0, 1.0, 2.0]) == (2.0, 3.0)
    values = [float(v) for v in range(1, 101)]
    assert percentile(values, 0.95) == 95.0 and percentile(values, 0.5) == 50.0
    assert summary_seconds(values) == (50.5, 95.0)
