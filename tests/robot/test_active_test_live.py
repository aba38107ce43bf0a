"""An active test on the real stack (seed Section 7.3): the robot is blocked, the supervisor does
not watch the laser, so drive command, wheels and vision leave ``{env}`` or ``{v}``; it asks the
laser service for a sweep (a Zenoh query), which sees the obstacle, and the diagnosis is ``{env}``."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

import mbd
from mbd.models.reader import load_model
from mbd.observers.session import open_session
from mbd.robot.faults import inject
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack
from mbd.supervision import EventKind
from mbd.supervision.active_tests import ZenohTester
from mbd.supervision.supervisor import Supervisor

from .robot_watch import Watch

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

LOOK = (
    '<test name="look" kind="query" key="robot/laser/sweep" reveals="obs_obstacle(l)" max-s="2" allowed="phase:idle"/>'
)


def model_with_test(tmp_path: Path) -> mbd.Model:
    source = Path(DEFAULT_MODEL)
    for item in source.parent.iterdir():
        if item.suffix == ".xml":
            shutil.copy(item, tmp_path / item.name)
    path = tmp_path / "with_test.xml"
    path.write_text(f'<model name="msl-test" format="1"><include href="{source.name}"/>{LOOK}</model>')
    return load_model(path)


def test_a_laser_sweep_tells_the_blocked_robot_from_a_vision_fault(stack: Stack, watch: Watch, tmp_path: Path) -> None:
    model = model_with_test(tmp_path)
    watch.wait_for(lambda v: v.get("drive_command(m)") is True and v.get("obs_move(v)") is True, timeout=20.0)
    inject("blocked", "env", endpoint=stack.endpoint)
    values = watch.wait_for(
        lambda v: (
            v.get("drive_command(m)") is True and v.get("obs_wheels(w)") is True and v.get("obs_move(v)") is False
        ),
        timeout=10.0,
    )
    picture = {a: v for a, v in values.items() if v is not None and a != "obs_obstacle(l)"}
    session = open_session(connect=[stack.endpoint], role="supervisor")
    try:
        time.sleep(0.3)
        software = frozenset(n for n, c in model.components.items() if c.type is None)
        sup = Supervisor(model, managed=software, stable=0.5, settle_for=1.0, tester=ZenohTester(session))
        sup.update(picture, 0.0)
        sup.update({}, 1.0)
    finally:
        session.close()
    started = next(e for e in sup.events if e.KIND is EventKind.TEST_STARTED)
    assert [list(d) for d in started.diagnoses] == [["env"], ["v"]]  # type: ignore[attr-defined]
    done = next(e for e in sup.events if e.KIND is EventKind.TEST)
    assert done.outcome == "ok", done  # type: ignore[attr-defined]
    assert dict(done.revealed) == {"obs_obstacle(l)": True}  # type: ignore[attr-defined]
    diagnosis = next(e for e in sup.events if e.KIND is EventKind.DIAGNOSIS)
    assert [list(d) for d in diagnosis.diagnoses] == [["env"]]  # type: ignore[attr-defined]
    print(f"test took {done.seconds * 1000:.1f} ms")  # type: ignore[attr-defined]
