"""``mbd demo`` end to end: the real stack, observers, supervisor and repair (docs/contracts.md section 5)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from mbd.observers.session import free_endpoint


def run_demo(*args: str, timeout: float = 150) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", "demo", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.live
@pytest.mark.timeout(500)
def test_demo_repairs_a_deadlocked_motion_service_and_reports_it(tmp_path: Path) -> None:
    report = tmp_path / "report.json"
    diagram = tmp_path / "timeline.png"
    endpoint = free_endpoint()
    done = run_demo(
        "--fault",
        "deadlock:MO",
        "--report",
        str(report),
        "--timeline",
        str(diagram),
        "--endpoint",
        endpoint,
        "--duration",
        "300",
        timeout=450,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    data = json.loads(report.read_text())
    assert data["fault"]["kind"] == "deadlock" and data["fault"]["target"] == "MO"
    fault_at = data["fault"]["at"]
    first = data["detections"][0]
    assert first["at"] >= fault_at
    assert first["observations"].get("correct(MotionDelta)") is False or any(
        d["observations"].get("correct(MotionDelta)") is False for d in data["detections"]
    )
    assert data["diagnoses"][0]["diagnoses"] == [["MO"]]
    assert data["diagnoses"][0]["at"] >= first["at"]  # the adaptive window: after the detection
    repair = data["repairs"][0]
    assert repair["stopped"] == ["BE", "MO"] and repair["started"] == ["MO", "BE"]
    assert repair["done_at"] >= repair["at"]
    assert data["recovered_at"] is not None and data["recovered_at"] >= repair["done_at"]
    assert data["healthy"] is True
    assert data["supervisor"]["rss_mb"] > 0 and data["supervisor"]["cpu_percent"] >= 0
    assert diagram.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    leftovers = [p for p in psutil.process_iter(["cmdline"]) if endpoint in " ".join(p.info["cmdline"] or [])]
    assert leftovers == []


@pytest.mark.live
def test_demo_rejects_an_unknown_fault_kind_with_one_line() -> None:
    done = run_demo("--fault", "explode:MO", timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "explode" in done.stderr


@pytest.mark.live
def test_demo_rejects_an_unknown_target_with_one_line() -> None:
    done = run_demo("--fault", "kill:NOPE", "--endpoint", free_endpoint(), timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "NOPE" in done.stderr


def test_timeline_of_a_run_is_drawn_from_what_it_recorded(tmp_path: Path) -> None:
    from mbd.robot.timeline import Timeline, draw_timeline

    timeline = Timeline(
        changes=[
            (0.5, "correct(MotionDelta)", True),
            (8.3, "correct(MotionDelta)", False),
            (14.9, "correct(MotionDelta)", True),
            (0.5, "obs_move(v)", None),
            (1.0, "obs_move(v)", True),
        ],
        faults=[{"kind": "deadlock", "target": "MO", "at": 8.0}],
        diagnoses=[{"at": 13.3, "diagnoses": [["MO"]], "seconds": 0.0003}],
        repairs=[{"at": 13.3, "done_at": 14.9, "stopped": ["BE", "MO"], "started": ["MO", "BE"]}],
        end=20.0,
        software=frozenset({"correct(MotionDelta)"}),
    )
    svg = tmp_path / "run.svg"
    draw_timeline(timeline, svg, "deadlocked MO")
    text = svg.read_text()
    assert text.startswith("<?xml") and "deadlocked MO" in text and "correct(MotionDelta)" in text
    assert not list(tmp_path.glob(".*tmp*"))  # written atomically, nothing left behind


@pytest.mark.live
def test_demo_rejects_a_timeline_file_of_unknown_kind() -> None:
    done = run_demo("--fault", "kill:MO", "--timeline", "run.gif", timeout=60)
    assert done.returncode == 2 and done.stdout == "" and "png" in done.stderr


def finished_demo(
    monkeypatch: pytest.MonkeyPatch, verdict: dict[str, object], faults: int, outcomes: list[bool]
) -> bool:
    from mbd.robot.demo import Demo

    demo = Demo()
    monkeypatch.setattr(demo, "health", lambda: verdict)
    demo.faults = [{"kind": "kill", "target": "MO", "at": 0.0}] * faults
    demo.outcomes = outcomes
    try:
        return demo.finish()
    finally:
        demo.close()


@pytest.mark.live
def test_the_end_of_run_check_needs_every_fault_handled_and_the_stack_healthy(monkeypatch: pytest.MonkeyPatch) -> None:
    healthy: dict[str, object] = {"healthy": True}
    sick: dict[str, object] = {"healthy": False, "false": ["obs_obstacle(l)"], "unknown": [], "components": []}
    assert finished_demo(monkeypatch, healthy, 2, [True, True]) is True
    assert finished_demo(monkeypatch, healthy, 2, [True]) is False  # the second fault never handled
    assert finished_demo(monkeypatch, healthy, 1, [False]) is False
    assert finished_demo(monkeypatch, sick, 1, [True]) is False  # the laser still sees the obstacle


@pytest.mark.live
def test_the_end_of_run_verdict_is_the_steady_picture_not_the_instant_after_it(monkeypatch: pytest.MonkeyPatch) -> None:
    from mbd.robot.demo import Demo

    calls: list[int] = []

    def healthy_then_a_passing_detection() -> dict[str, object]:
        calls.append(1)
        steady = time.monotonic() - started < 1.6  # healthy for longer than the 1 s hold, then not
        return {"healthy": True} if steady else {"healthy": False, "false": ["obs_wheels(w)"]}

    demo = Demo()
    monkeypatch.setattr(demo, "health", healthy_then_a_passing_detection)
    demo.faults, demo.outcomes = [{"kind": "kill", "target": "MO", "at": 0.0}], [True]
    started = time.monotonic()
    try:
        assert demo.finish(settle=5.0) is True
        flapping = iter([{"healthy": True}, {"healthy": False}] * 1000)
        monkeypatch.setattr(demo, "health", lambda: next(flapping))
        assert demo.finish(settle=1.5) is False  # never healthy for a whole second
    finally:
        demo.close()


def test_a_fault_counts_as_handled_only_when_diagnosed_then_repaired_or_found() -> None:
    from mbd.supervision import Diagnosis, Finding, Repair
    from mbd.supervision.report import handled

    diagnosis = Diagnosis(10.0, diagnoses=(("MO",),))
    assert not handled([diagnosis], 9.0)
    assert not handled([diagnosis, Repair(11.0, outcome="failed")], 9.0)
    assert handled([diagnosis, Repair(11.0, outcome="repaired")], 9.0)
    assert handled([Diagnosis(10.0, diagnoses=(("env",),)), Finding(10.0, diagnoses=(("env",),))], 9.0)
    assert not handled([diagnosis, Repair(11.0, outcome="repaired")], 12.0)  # before the fault: not this one


def test_the_report_is_read_from_the_event_log_in_seconds_since_the_start() -> None:
    from mbd.supervision import Detection, Diagnosis, Recovered, Repair, RepairStarted
    from mbd.supervision.report import build_report

    start = 1_000.0
    events = [
        Detection(1_003.0, observations={"drive_command(m)": True}),  # a passing one, before the fault
        Detection(1_008.3, observations={"correct(MotionDelta)": False}),
        Diagnosis(1_009.0, diagnoses=(("MO",),), seconds=0.0002),
        RepairStarted(1_009.1, "a1", ("BE", "MO"), ("MO", "BE")),
        Repair(1_011.0, "a1", "repaired", ("BE", "MO"), ("MO", "BE"), (), 1_009.1, 1_011.0),
        Recovered(1_011.2),
    ]
    data = build_report(
        events,
        start,
        [{"kind": "deadlock", "target": "MO", "at": 1_008.0}],
        healthy=True,
        supervisor={"cpu_percent": 0.5, "rss_mb": 60.0},
    )
    assert data["fault"] == {"kind": "deadlock", "target": "MO", "at": 8.0}
    assert data["detections"] == [{"at": 8.3, "observations": {"correct(MotionDelta)": False}}]
    assert data["diagnoses"] == [{"at": 9.0, "diagnoses": [["MO"]], "seconds": 0.0002}]
    assert data["repairs"] == [
        {
            "at": 9.1,
            "stopped": ["BE", "MO"],
            "started": ["MO", "BE"],
            "actions": [],
            "done_at": 11.0,
            "outcome": "repaired",
        }
    ]
    assert data["recovered_at"] == 11.2 and data["healthy"] is True
    assert data["faults"] == [data["fault"]] and data["findings"] == []


def test_the_report_lists_the_hardware_actions_of_a_repair_and_the_findings() -> None:
    from mbd.events import Action
    from mbd.supervision import Detection, Diagnosis, Finding, Recovered, Repair, RepairStarted
    from mbd.supervision.report import build_report

    start = 1_000.0
    events = [
        Detection(1_002.5, observations={"obs_wheels(w)": False}),
        Diagnosis(1_003.0, diagnoses=(("w",),)),
        RepairStarted(1_003.1, "a1", (), ()),
        Action(1_003.2, "w", "reset-encoders", "done", "robot/motion/reset_encoders answered ok"),
        Repair(1_003.3, "a1", "repaired", (), (), (), 1_003.1, 1_003.3),
        Recovered(1_003.5),
        Diagnosis(1_010.0, diagnoses=(("env",),)),
        Finding(1_010.0, diagnoses=(("env",),), observations={"obs_move(v)": False}),
        Recovered(1_012.0),
    ]
    faults = [
        {"kind": "encoder-hang", "target": "w", "at": 1_002.0},
        {"kind": "blocked", "target": "env", "at": 1_009.0},
    ]
    data = build_report(events, start, faults, healthy=True)
    assert data["repairs"] == [
        {
            "at": 3.1,
            "stopped": [],
            "started": [],
            "done_at": 3.3,
            "outcome": "repaired",
            "actions": [{"at": 3.2, "component": "w", "action": "reset-encoders", "outcome": "done"}],
        }
    ]
    assert data["findings"] == [{"at": 10.0, "diagnoses": [["env"]], "observations": {"obs_move(v)": False}}]
    assert [f["target"] for f in data["faults"]] == ["w", "env"] and data["fault"]["target"] == "w"
