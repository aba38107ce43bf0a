"""A release: one version everywhere, a changelog entry for it, an sdist and a wheel that
``twine check`` accepts, a wheel of the project's files only, and the sdist installed in a
fresh environment running ``mbd diagnose`` and ``mbd validate`` from another folder."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path
from typing import Iterator

import pytest

import mbd

from .installs import Installed, make_venv

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session

REPO = Path(__file__).resolve().parents[2]
PACKAGES = {"mbd"}  # the folders observers/, robot/, sam_models/ install as mbd.observers, ...


def _sources(target: Path) -> Path:
    """The files git tracks (what a release is made from), or the whole tree without git."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, timeout=60)
    names = [n for n in listed.stdout.decode().split("\0") if n] if listed.returncode == 0 else []
    if not names:
        names = [str(p.relative_to(REPO)) for p in REPO.rglob("*") if p.is_file() and ".git" not in p.parts]
    for name in names:
        origin = REPO / name
        if origin.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(origin, target / name)
    return target


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    for module in ("build", "twine"):
        if importlib.util.find_spec(module) is None:
            pytest.fail(f"{module} is missing: pip install -e '.[dev]'")
    root = tmp_path_factory.mktemp("release")
    source = _sources(root / "src")
    out = root / "dist"
    done = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(source)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "Package would be ignored" not in done.stdout + done.stderr
    yield out


def test_the_version_has_one_source_and_a_changelog_entry() -> None:
    assert importlib.metadata.version("mbd") == mbd.__version__
    done = subprocess.run([sys.executable, "-m", "mbd", "--version"], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == f"mbd {mbd.__version__}"
    assert 'dynamic = ["version"]' in (REPO / "pyproject.toml").read_text()
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", (REPO / "CHANGELOG.md").read_text(), re.M)
    assert releases and releases[0] == mbd.__version__  # the newest entry is this version


@pytest.mark.timeout(900)
def test_twine_accepts_the_sdist_and_the_wheel(dist: Path) -> None:
    files = sorted(dist.iterdir())
    assert [f.name for f in files] == [f"mbd-{mbd.__version__}-py3-none-any.whl", f"mbd-{mbd.__version__}.tar.gz"]
    done = subprocess.run(
        [sys.executable, "-m", "twine", "check", "--strict", *map(str, files)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.timeout(900)
def test_the_wheel_holds_only_the_projects_files(dist: Path) -> None:
    (wheel,) = dist.glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/", 1)[0] for name in names}
    assert tops == PACKAGES | {f"mbd-{mbd.__version__}.dist-info"}
    assert not [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".egg-info"))]
    assert "mbd/systemd/units/mbd-supervise@.service" in names and "mbd/py.typed" in names
    metadata = zipfile.ZipFile(wheel).read(f"mbd-{mbd.__version__}.dist-info/METADATA").decode()
    assert {"Provides-Extra: plot", "Provides-Extra: web", "Provides-Extra: ros2"} <= set(metadata.splitlines())
    assert "License-Expression: MIT" in metadata
    sdist_names = tarfile.open(next(dist.glob("*.tar.gz"))).getnames()
    assert f"mbd-{mbd.__version__}/CHANGELOG.md" in sdist_names and f"mbd-{mbd.__version__}/LICENSE" in sdist_names


@pytest.mark.timeout(900)
def test_the_sdist_installs_and_diagnoses_from_another_folder(dist: Path, tmp_path: Path) -> None:
    (sdist,) = dist.glob("*.tar.gz")
    venv = make_venv(tmp_path)
    done = subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            "--no-build-isolation",
            str(sdist),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    installed = Installed(tmp_path, venv)
    robot = installed.shipped("robot.xml")
    assert robot.resolve().is_relative_to(venv.resolve())
    done = installed.run(
        installed.bin / "mbd", "diagnose", robot, installed.shipped("obs/mo_deadlock.json"), "--format", "json"
    )
    assert done.returncode == 1, done.stderr
    assert json.loads(done.stdout)["diagnoses"] == [["MO"]]
    done = installed.run(installed.bin / "mbd", "validate", installed.shipped("msl.xml"))
    assert done.returncode == 0 and "valid" in done.stdout, done.stderr


def test_a_command_whose_extra_is_missing_says_which_in_one_line(tmp_path: Path) -> None:
    from mbd.events import EventLog, Started, Stopped

    events = tmp_path / "events.jsonl"
    log = EventLog(events)
    log.append(Started(1000.0, model="m", pid=1, stable="auto", dry_run=False))
    log.append(Stopped(1002.0, reason="duration reached", repair="none"))
    log.close()
    hide = "import sys; sys.modules['aiohttp'] = None; sys.modules['matplotlib'] = None; "
    run = "from mbd.cli.main import main; sys.exit(main(sys.argv[1:]))"
    model = str(REPO / "sam_models" / "user_stack" / "pipeline.xml")
    for argv, extra in (
        (["supervise", model, "--launch", "--http", "127.0.0.1:0"], "web"),
        (["timeline", str(events), "-o", str(tmp_path / "run.png")], "plot"),
    ):
        done = subprocess.run(
            [sys.executable, "-c", hide + run, *argv], capture_output=True, text=True, timeout=60, cwd=REPO
        )
        assert done.returncode == 2, done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
        assert f"pip install 'mbd[{extra}]'" in done.stderr


def test_ros2_support_without_its_extra_names_it() -> None:
    probe = (
        "import sys; sys.modules['rosbags'] = None\n"
        "from mbd.extras import MissingExtra\n"
        "from mbd.observers.ros2.wire import typestore\n"
        "try:\n    typestore()\nexcept MissingExtra as error:\n    print(error)\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, cwd=REPO)
    assert done.returncode == 0, done.stderr
    assert "pip install 'mbd[ros2]'" in done.stdout
