"""The shipped unit files: ``systemd-analyze verify`` accepts each, and they hold what a
reviewer expects of a daemon (notify, watchdog, restart, state directory, sandbox)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.systemd.units import render_units

REPO = Path(__file__).resolve().parents[2]
MSL = REPO / "sam_models" / "msl.xml"


def _systemd_analyze() -> str:
    found = shutil.which("systemd-analyze")
    if found is None and os.geteuid() == 0 and shutil.which("apt-get"):
        subprocess.run(["apt-get", "install", "-y", "-qq", "systemd"], capture_output=True, timeout=600)
        found = shutil.which("systemd-analyze")
    if found is None:
        pytest.fail("systemd-analyze is missing: install Debian's package 'systemd'")
    return found


def _mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mbd", *args], capture_output=True, text=True, timeout=60)


def _verify(folder: Path, unit: str, *, user: bool) -> None:
    command = [_systemd_analyze(), "verify", *(["--user"] if user else []), str(folder / unit)]
    env = dict(os.environ)
    if user:  # a user's manager needs its runtime folder
        runtime = folder / "runtime"
        runtime.mkdir(mode=0o700, exist_ok=True)
        env["XDG_RUNTIME_DIR"] = str(runtime)
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=folder, env=env)
    lines = [
        line
        for line in (done.stdout + done.stderr).splitlines()
        if line.strip() and "Failed to connect to bus" not in line
    ]
    assert done.returncode == 0 and not lines, "\n".join(lines)


@pytest.mark.live
@pytest.mark.parametrize("user", [False, True], ids=["system", "user"])
def test_systemd_analyze_verify_accepts_every_written_unit(tmp_path: Path, user: bool) -> None:
    done = _mbd("systemd-units", "-o", str(tmp_path), "--model", str(MSL), *(["--user"] if user else []))
    assert done.returncode == 0, done.stderr
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert written == ["mbd-robot.service", "mbd-supervise@.service", "mbd-supervise@msl-robot.service.d/model.conf"]
    assert "systemctl" in done.stdout and "enable" in done.stdout
    _verify(tmp_path, "mbd-robot.service", user=user)
    # a template is verified through an instance of it, with the instance's drop-in beside it
    instance = tmp_path / "mbd-supervise@msl-robot.service"
    instance.write_text((tmp_path / "mbd-supervise@.service").read_text())
    _verify(tmp_path, instance.name, user=user)
    assert f"MBD_MODEL={MSL.resolve()}" in (tmp_path / "mbd-supervise@msl-robot.service.d" / "model.conf").read_text()


def test_the_units_are_notify_services_with_a_watchdog_a_restart_policy_and_a_sandbox() -> None:
    for unit in render_units(python="/opt/mbd/bin/python"):
        lines = set(unit.text.splitlines())
        assert {
            "Type=notify",
            "NotifyAccess=main",
            "Restart=on-failure",
            "StateDirectory=mbd",
            "NoNewPrivileges=yes",
            "ProtectSystem=strict",
            "ProtectHome=yes",
            "PrivateTmp=yes",
            "User=mbd",
            "CapabilityBoundingSet=",
        } <= lines, unit.path
        assert any(line.startswith("WatchdogSec=") for line in lines)
        assert any(line.startswith("ExecStart=/opt/mbd/bin/python -m mbd ") for line in lines)
        assert not any(line.startswith("ReadWritePaths=") for line in lines)  # the state directory is enough


def test_an_interpreter_under_a_home_folder_keeps_home_readable() -> None:
    robot = render_units(python="/home/robot/venv/bin/python")[0]
    assert "ProtectHome=read-only" in robot.text.splitlines()


@pytest.mark.live
def test_bad_options_are_one_line_and_exit_2(tmp_path: Path) -> None:
    for args, said in (
        (["-o", str(tmp_path / "missing")], "no such folder"),
        (["-o", str(tmp_path), "--model", str(tmp_path / "none.xml")], "none.xml"),
        (["-o", str(tmp_path), "--python", "python3"], "absolute path"),
    ):
        done = _mbd("systemd-units", *args)
        assert done.returncode == 2, done.stderr
        assert said in done.stderr and len(done.stderr.strip().splitlines()) == 1
