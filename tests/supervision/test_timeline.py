"""The timing diagram of a recorded run: from the events, through the library and ``mbd timeline``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.errors import UsageError
from mbd.events import (
    Detection,
    Diagnosis,
    Event,
    EventLog,
    Finding,
    Observation,
    Plan,
    Recovered,
    Repair,
    RepairStarted,
    Started,
)
from mbd.supervision.timeline import draw_timeline, timeline_data

T0 = 1_800_000_000.0


def deadlocked_mo() -> list[Event]:
    return [
        Started(T0, model="msl-robot", pid=1),
        Observation(T0 + 0.5, atom="correct(MotionDelta)", value=True),
        Observation(T0 + 0.5, atom="obs_move(v)", value=None),
        Observation(T0 + 1.0, atom="obs_move(v)", value=True),
        Observation(T0 + 8.3, atom="correct(MotionDelta)", value=False),
        Detection(T0 + 8.3, observations={"correct(MotionDelta)": False}),
        Diagnosis(T0 + 13.3, diagnoses=(("MO",),), conflicts=(("MO",),), seconds=0.0003),
        Plan(T0 + 13.3, diagnoses=(("MO",),), chosen=("BE", "MO"), stop_order=("BE", "MO"), start_order=("MO", "BE")),
        RepairStarted(T0 + 13.4, attempt="a1", stop_order=("BE", "MO"), start_order=("MO", "BE")),
        Repair(T0 + 14.9, attempt="a1", outcome="repaired", stopped=("BE", "MO"), started=("MO", "BE")),
        Observation(T0 + 15.5, atom="correct(MotionDelta)", value=True),
        Recovered(T0 + 18.0),
    ]


def test_rows_come_from_observations_and_marks_from_what_the_supervisor_concluded() -> None:
    data = timeline_data(deadlocked_mo(), faults=[(T0 + 8.0, "deadlock MO")])
    assert data.origin == T0 and data.end == 18.0
    assert [r.atom for r in data.rows] == ["correct(MotionDelta)", "obs_move(v)"]  # software first
    motion = data.rows[0]
    assert [(s.start, s.width, s.value) for s in motion.segments] == [
        (0.5, 7.8, True),
        (8.3, 7.2, False),
        (15.5, 2.5, True),
    ]
    assert data.rows[1].hardware and data.rows[1].segments[0].value is None
    assert [(m.kind, m.at) for m in data.marks] == [
        ("fault", 8.0),
        ("detection", 8.3),
        ("diagnosis", 13.3),
        ("recovered", 18.0),
    ]
    assert data.marks[2].label == "AB: {MO}"
    [span] = data.spans
    assert (span.start, span.end, span.outcome, span.label) == (13.4, 14.9, "repaired", "restart BE MO")


def test_a_repair_still_running_is_shaded_to_the_right_edge() -> None:
    events = deadlocked_mo()[:9]
    data = timeline_data(events, end=T0 + 20)
    [span] = data.spans
    assert span.start == 13.4 and span.end == 20.0 and span.outcome == ""


def test_a_finding_is_a_mark_not_a_repair() -> None:
    events = [Observation(T0, atom="obs_move(v)", value=False), Finding(T0 + 5, diagnoses=(("env",),))]
    data = timeline_data(events)
    assert [m.label for m in data.marks] == ["finding: {env}"] and data.spans == ()


def test_nothing_to_draw_is_a_usage_error(tmp_path: Path) -> None:
    with pytest.raises(UsageError):
        draw_timeline([], tmp_path / "x.png")
    with pytest.raises(UsageError, match="must end in"):
        draw_timeline(deadlocked_mo(), tmp_path / "x.gif")


@pytest.mark.parametrize("suffix", [".png", ".svg", ".html"])
def test_the_diagram_is_written_atomically_in_each_kind(tmp_path: Path, suffix: str) -> None:
    target = tmp_path / f"run{suffix}"
    draw_timeline(deadlocked_mo(), target, faults=[(T0 + 8.0, "deadlock MO")], title="deadlocked MO")
    data = target.read_bytes()
    if suffix == ".png":
        assert data.startswith(b"\x89PNG")
    else:
        text = data.decode()
        assert "deadlocked MO" in text
        if suffix == ".svg":
            assert text.startswith("<?xml") and "correct(MotionDelta)" in text
        else:  # self-contained: the script and the data inlined, nothing fetched
            assert "MbdTimeline.draw" in text and "correct(MotionDelta)" in text
            assert "src=" not in text and "http://" not in text.replace("http://www.w3.org/2000/svg", "")
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def run_mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.live
def test_mbd_timeline_draws_any_recorded_event_log(tmp_path: Path) -> None:
    log_path = tmp_path / "events.jsonl"
    with EventLog(log_path) as log:
        log.extend(deadlocked_mo())
    for suffix in (".svg", ".html"):
        out = tmp_path / f"run{suffix}"
        done = run_mbd("timeline", str(log_path), "-o", str(out), "--fault", "8:deadlock MO")
        assert done.returncode == 0 and done.stderr == "", done.stderr
        assert "deadlock MO" in out.read_text()


@pytest.mark.live
@pytest.mark.parametrize(
    "content, output, needle",
    [
        (None, "run.png", "events.jsonl"),  # no such file
        ('{"kind": "diagnosis", "at": 1}\nnot json\n', "run.png", "events.jsonl:2"),
        ("", "run.png", "no events"),
        ('{"kind": "recovered", "at": 1}\n', "run.gif", "must end in"),
    ],
)
def test_mbd_timeline_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, content: str | None, output: str, needle: str
) -> None:
    events = tmp_path / "events.jsonl"
    if content is not None:
        events.write_text(content)
    done = run_mbd("timeline", str(events), "-o", str(tmp_path / output))
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and needle in done.stderr, done.stderr


@pytest.mark.live
def test_mbd_timeline_rejects_a_bad_fault_mark(tmp_path: Path) -> None:
    events = tmp_path / "events.jsonl"
    events.write_text(json.dumps({"kind": "recovered", "at": 1.0}) + "\n")
    done = run_mbd("timeline", str(events), "-o", str(tmp_path / "x.svg"), "--fault", "soon:MO")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1


def test_the_software_rows_are_the_ones_the_started_event_names_never_told_by_their_names() -> None:
    events = deadlocked_mo()
    events[0] = Started(T0, model="msl-robot", pid=1, software=("correct(MotionDelta)",))
    events.insert(1, Observation(T0 + 0.5, atom="correctly_parked(v)", value=True))  # a name, not a kind
    rows = {r.atom: r.hardware for r in timeline_data(events).rows}
    assert rows == {"correct(MotionDelta)": False, "correctly_parked(v)": True, "obs_move(v)": True}
    assert [r.atom for r in timeline_data(events).rows][0] == "correct(MotionDelta)"  # software first
    said = {r.atom: r.hardware for r in timeline_data(events, software={"obs_move(v)"}).rows}
    assert said == {"correct(MotionDelta)": True, "correctly_parked(v)": True, "obs_move(v)": False}
    old = {r.atom: r.hardware for r in timeline_data(deadlocked_mo()).rows}  # a log that does not say
    assert old == {"correct(MotionDelta)": True, "obs_move(v)": True}
