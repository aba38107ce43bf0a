"""A normal (non-editable) install from the wheel works from any folder.

The wheel is built from a copy of the sources, installed into a fresh virtual
environment (the dependencies come from the running environment, so nothing is
downloaded; mbd itself only from the wheel), and ``mbd diagnose``, ``mbd
validate`` and ``mbd demo --fault kill:WM`` run from a folder outside the clone
on the models that ship inside the package.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Iterator

import psutil
import pytest

from mbd.observers.session import free_endpoint

from .installs import Installed, make_venv

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

REPO = Path(__file__).resolve().parents[2]
ROBOT_FRAMEWORK = "robotframework>=7,<8"
SOURCES = ("README.md", "pyproject.toml", "setup.py", "mbd", "observers", "robot", "sam_models")


def _build_wheel(root: Path) -> Path:
    source = root / "src"
    for name in SOURCES:
        origin = REPO / name
        if origin.is_dir():
            shutil.copytree(origin, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            source.mkdir(parents=True, exist_ok=True)
            shutil.copy2(origin, source / name)
    dist = root / "dist"
    isolation: list[str] | None = (
        [] if importlib.util.find_spec("setuptools") and importlib.util.find_spec("wheel") else None
    )
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)]
    if isolation is not None:
        command.insert(4, "--no-build-isolation")  # the dev extra brings setuptools and wheel
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    (wheel,) = dist.glob("mbd-*.whl")
    return wheel


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Installed]:
    root = tmp_path_factory.mktemp("wheel")
    wheel = _build_wheel(root)
    venv = make_venv(root)
    done = subprocess.run(
        [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    # Robot Framework installs a top-level package named ``robot``: mbd must live beside it
    done = subprocess.run(
        [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", ROBOT_FRAMEWORK],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, f"cannot install {ROBOT_FRAMEWORK} from the package index: {done.stderr[-2000:]}"
    yield Installed(root, venv)


@pytest.mark.timeout(600)
def test_mbd_comes_from_the_wheel_and_its_models_from_the_package(installed: Installed) -> None:
    done = installed.run(
        installed.python,
        "-c",
        "import mbd, mbd.observers, mbd.robot, mbd.sam_models; "
        "print(mbd.__file__, mbd.observers.__file__, mbd.robot.__file__, mbd.sam_models.__file__)",
    )
    assert done.returncode == 0, done.stderr
    for module in done.stdout.split():
        assert Path(module).resolve().is_relative_to(installed.venv.resolve()), module
    for name in ("msl.xml", "robot.xml", "obs/wm_dead.json"):
        assert installed.shipped(name).resolve().is_relative_to(installed.venv.resolve())
    for package in ("mbd", "mbd.observers", "mbd.robot"):
        done = installed.run(
            installed.python,
            "-c",
            f"import {package}, pathlib; print((pathlib.Path({package}.__file__).parent / 'py.typed').is_file())",
        )
        assert done.stdout.strip() == "True", package


@pytest.mark.timeout(600)
def test_robot_framework_keeps_its_robot_package_beside_mbd(installed: Installed) -> None:
    done = installed.run(
        installed.python,
        "-c",
        "import robot, robot.version, mbd.robot.keys; "
        "print(robot.version.VERSION, robot.__file__, mbd.robot.keys.__file__)",
    )
    assert done.returncode == 0, done.stderr
    version, framework, ours = done.stdout.split()
    assert version.startswith("7.") and "site-packages/robot/" in framework, framework
    assert "site-packages/mbd/robot/" in ours, ours


@pytest.mark.timeout(600)
def test_diagnose_and_validate_run_outside_the_clone(installed: Installed) -> None:
    done = installed.run(
        installed.bin / "mbd",
        "diagnose",
        installed.shipped("robot.xml"),
        installed.shipped("obs/wm_spawned.json"),
        "--prover",
        "ltur",
        "--format",
        "json",
    )
    assert done.returncode == 1, done.stderr
    assert json.loads(done.stdout)["diagnoses"] == [["WM"]]
    done = installed.run(
        installed.bin / "mbd",
        "diagnose",
        installed.shipped("drive_laser.xml"),
        installed.shipped("obs/blocked_laser.json"),
    )
    assert done.returncode == 1 and "{env}" in done.stdout, done.stderr  # includes the shipped type library
    done = installed.run(installed.bin / "mbd", "validate", installed.shipped("msl.xml"))
    assert done.returncode == 0 and "27 observers" in done.stdout, done.stderr
    bad = installed.elsewhere / "bad.xml"
    bad.write_text(
        installed.shipped("msl.xml")
        .read_text()
        .replace('<observer kind="processes" component="WM"/>', '<observer kind="processes" componnet="WM"/>')
    )
    done = installed.run(installed.bin / "mbd", "validate", bad)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.splitlines()) == 1 and done.stderr.startswith(f"{bad}:"), done.stderr


@pytest.mark.timeout(600)
def test_demo_repairs_a_killed_world_model_outside_the_clone(installed: Installed) -> None:
    endpoint = free_endpoint()
    report = installed.elsewhere / "report.json"
    done = installed.run(
        installed.bin / "mbd",
        "demo",
        "--fault",
        "kill:WM",
        "--endpoint",
        endpoint,
        "--stable",
        "1",
        "--duration",
        "150",
        "--report",
        report,
        timeout=240,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    data = json.loads(report.read_text())
    assert data["diagnoses"][0]["diagnoses"] == [["WM"]]
    assert data["healthy"] is True and data["recovered_at"] is not None
    leftovers = [p for p in psutil.process_iter(["cmdline"]) if endpoint in " ".join(p.info["cmdline"] or [])]
    assert leftovers == []
