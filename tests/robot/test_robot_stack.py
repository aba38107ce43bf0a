"""Faults on the real stack: child processes, Zenoh on loopback, python-can over socketcand."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import psutil
import pytest

import mbd
from mbd.models.reader import load_model
from mbd.observers.session import free_endpoint, open_session
from mbd.repair.zenoh_control import ZenohProcessControl
from mbd.robot.faults import inject
from mbd.robot.keys import CALL_KEYS
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.robot.predictions import predicted_observations

from .robot_watch import Watch

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

MODEL = load_model(DEFAULT_MODEL)
SAM_ATOMS = set(predicted_observations(MODEL, "none", "MO"))
HARDWARE_ATOMS = ("drive_command(m)", "obs_wheels(w)", "obs_move(v)", "obs_obstacle(l)")


def sam(values: dict[str, bool | None]) -> dict[str, bool | None]:
    return {atom: values.get(atom) for atom in SAM_ATOMS}


@pytest.mark.parametrize(
    ("kind", "target"),
    [("deadlock", "MO"), ("deadlock", "CAN"), ("kill", "LASER"), ("kill", "WM"), ("spawn", "WM"), ("sigstop", "OT")],
)
def test_software_fault_turns_exactly_the_predicted_observations(
    stack: Stack, watch: Watch, kind: str, target: str
) -> None:
    watch.wait_for(lambda v: all(v.get(a) is True for a in SAM_ATOMS), timeout=8.0)
    inject(kind, target, endpoint=stack.endpoint, count=3)
    predicted = predicted_observations(MODEL, kind, target)
    values = watch.wait_for(lambda v: sam(v) == predicted, timeout=8.0)
    assert sam(values) == predicted
    result = mbd.Diagnoser(MODEL).diagnose({a: v for a, v in sam(values).items() if v is not None})
    # A spawned process leaves the outputs correct; the failed process observation alone
    # points at the component (docs/contracts.md section 1, step 4).
    assert result.diagnoses == [[target]]
    if kind == "sigstop":
        inject("sigcont", target, endpoint=stack.endpoint)


def _hardware(values: dict[str, bool | None]) -> dict[str, bool | None]:
    return {atom: values.get(atom) for atom in HARDWARE_ATOMS}


@pytest.mark.parametrize(
    ("kind", "target", "expected", "diagnoses"),
    [
        # seed Section 7.3: drive command given, wheels turning, no motion seen, obstacle seen
        (
            "blocked",
            "env",
            {"drive_command(m)": True, "obs_wheels(w)": True, "obs_move(v)": False, "obs_obstacle(l)": True},
            [["env"]],
        ),
        # seed Section 7.2: the encoder reports no motion while the robot moves
        (
            "encoder-hang",
            "w",
            {"drive_command(m)": True, "obs_wheels(w)": False, "obs_move(v)": True, "obs_obstacle(l)": False},
            [["w"]],
        ),
        (
            "dead-motor",
            "m",
            {"drive_command(m)": True, "obs_wheels(w)": False, "obs_move(v)": False, "obs_obstacle(l)": False},
            [["m"]],
        ),
        # carried while the robot waits: motion seen without drive command or turning wheels
        (
            "carried",
            "env",
            {"drive_command(m)": False, "obs_wheels(w)": False, "obs_move(v)": True, "obs_obstacle(l)": False},
            [["env"], ["v"], ["w"]],
        ),
    ],
)
def test_hardware_fault_produces_the_seeds_observations(
    stack: Stack, watch: Watch, kind: str, target: str, expected: dict[str, bool], diagnoses: list[list[str]]
) -> None:
    # the drive faults show while the robot is told to move, being carried while it waits
    driving = kind != "carried"
    watch.wait_for(lambda v: v.get("drive_command(m)") is driving and v.get("obs_move(v)") is driving, timeout=15.0)
    inject(kind, target, endpoint=stack.endpoint)
    values = watch.wait_for(lambda v: _hardware(v) == expected, timeout=12.0)
    assert _hardware(values) == expected
    assert sam(values) == {atom: True for atom in SAM_ATOMS}  # the software is fine
    observed = {a: v for a, v in values.items() if v is not None and a in SAM_ATOMS | set(HARDWARE_ATOMS)}
    assert mbd.Diagnoser(MODEL).diagnose(observed).diagnoses == diagnoses


def test_remote_process_control_restarts_motion_and_behaviour_in_order(stack: Stack, watch: Watch) -> None:
    inject("deadlock", "MO", endpoint=stack.endpoint)
    watch.wait_for(lambda v: v.get("correct(MotionDelta)") is False, timeout=5.0)
    session = open_session(connect=[stack.endpoint], role="supervisor")
    try:
        remote = ZenohProcessControl(session)
        assert set(remote.components()) == {c for c in stack.order}
        before = remote.status("MO").pids
        for name in ("BE", "MO"):
            assert remote.stop(name).state == "stopped"
        for name in ("MO", "BE"):
            remote.start(name)
            assert remote.wait_ready(name, remote.ready_timeout(name))
        assert [s.state for s in remote.statuses() if s.component in ("MO", "BE")] == ["running", "running"]
        assert remote.status("MO").pids != before
    finally:
        session.close()
    values = watch.wait_for(lambda v: all(v.get(a) is True for a in SAM_ATOMS), timeout=10.0)
    assert sam(values) == {atom: True for atom in SAM_ATOMS}


def _stack_processes(root: psutil.Process) -> list[psutil.Process]:
    try:
        return list(root.children(recursive=True))
    except psutil.NoSuchProcess:
        return []


@pytest.mark.parametrize("how", ["duration", "sigint", "sigterm"])
def test_no_process_survives_the_stacks_exit(tmp_path, how: str) -> None:
    endpoint = free_endpoint()
    duration = "6" if how == "duration" else "60"
    command = [
        sys.executable,
        "-c",
        "import sys; from mbd.cli.main import main; sys.exit(main())",
        "robot",
        "--endpoint",
        endpoint,
        "--duration",
        duration,
    ]
    launcher = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seen: dict[int, psutil.Process] = {}
    try:
        assert launcher.stdout is not None
        line = launcher.stdout.readline()
        assert "robot stack up" in line, line
        for proc in _stack_processes(psutil.Process(launcher.pid)):
            seen[proc.pid] = proc
        assert len(seen) >= 12  # the simulator and eleven services
        inject("spawn", "PL", endpoint=endpoint, count=3)  # helpers must not be left behind either
        for proc in _stack_processes(psutil.Process(launcher.pid)):
            seen[proc.pid] = proc
        if how == "sigint":
            launcher.send_signal(signal.SIGINT)
        elif how == "sigterm":
            launcher.send_signal(signal.SIGTERM)
        assert launcher.wait(timeout=30) == 0
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
    time.sleep(0.3)
    survivors = [p.pid for p in seen.values() if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    assert survivors == []


@pytest.mark.parametrize(("kind", "target", "restarted"), [("deadlock", "MO", ["MO", "BE"]), ("kill", "WM", ["WM"])])
def test_supervised_repair_through_the_launchers_zenoh_process_control_recovers_the_stack(
    stack: Stack, watch: Watch, kind: str, target: str, restarted: list[str]
) -> None:
    from mbd.repair import RepairExecutor, parse_policy, plan_repair

    watch.wait_for(lambda v: all(v.get(a) is True for a in SAM_ATOMS), timeout=8.0)
    inject(kind, target, endpoint=stack.endpoint)
    predicted = predicted_observations(MODEL, kind, target)
    values = watch.wait_for(lambda v: sam(v) == predicted, timeout=8.0)
    result = mbd.Diagnoser(MODEL).diagnose({a: v for a, v in sam(values).items() if v is not None})
    assert result.diagnoses == [[target]]
    plan = plan_repair(MODEL, result.diagnoses)
    assert list(plan.start_order) == restarted
    session = open_session(connect=[stack.endpoint], role="supervisor")
    try:
        report = RepairExecutor(ZenohProcessControl(session), parse_policy(MODEL)).execute(plan)
    finally:
        session.close()
    assert report.outcome == "repaired"
    values = watch.wait_for(lambda v: all(v.get(a) is True for a in SAM_ATOMS), timeout=10.0)
    assert sam(values) == {atom: True for atom in SAM_ATOMS}


def test_resetting_the_encoder_circuit_over_can_repairs_a_hung_encoder(stack: Stack, watch: Watch) -> None:
    watch.wait_for(lambda v: v.get("drive_command(m)") is True and v.get("obs_move(v)") is True, timeout=15.0)
    inject("encoder-hang", "w", endpoint=stack.endpoint)
    values = watch.wait_for(lambda v: v.get("obs_wheels(w)") is False and v.get("obs_move(v)") is True, timeout=8.0)
    assert values.get("obs_wheels(w)") is False
    session = open_session(connect=[stack.endpoint], role="supervisor")
    try:
        replies = list(session.get(CALL_KEYS["ResetEncoders"], payload=b"{}", timeout=3.0))
        assert replies and replies[0].ok is not None
    finally:
        session.close()
    # with odometry hung the world model never sees the robot arrive, so it is still driving
    values = watch.wait_for(lambda v: v.get("obs_wheels(w)") is True, timeout=8.0)
    assert values.get("obs_wheels(w)") is True and values.get("drive_command(m)") is True
