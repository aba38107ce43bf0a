"""``mbd observe`` as a user meets it, and the package's boundary and exports."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from mbd.observers.cli import format_change
from mbd.observers.monitor import Change

PACKAGE = Path(__file__).resolve().parents[2] / "observers"
MBD = [sys.executable, "-c", "import sys; from mbd.cli.main import main; sys.exit(main())"]

MODEL = """<model name="t" format="1">
  <component name="MO" processes="1"><output connection="MotionDelta"/></component>
  <connection name="MotionDelta" kind="event" key="test/observe/delta"/>
{observers}
</model>
"""


def mbd(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*MBD, *args], capture_output=True, text=True, timeout=60)


@pytest.mark.live
@pytest.mark.parametrize(
    "observers, fragment",
    [
        (
            '  <observer kind="periodic" connection="MotionDelta"/>',
            ":4: <observer kind='periodic'> needs the attribute 'period-ms'",
        ),
        ('  <observer kind="telepathy"/>', ":4: no observer kind 'telepathy'"),
        (
            '  <observer kind="value" connection="MotionDelta" atom="obs_move(v)" threshold="x"/>',
            ":4: threshold='x' is not a number",
        ),
    ],
)
def test_observe_with_a_bad_observer_prints_one_line_and_exits_2(tmp_path: Path, observers: str, fragment: str) -> None:
    model = tmp_path / "bad.xml"
    model.write_text(MODEL.format(observers=observers))
    result = mbd("observe", str(model), "--duration", "0")
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"{model}{fragment}")


@pytest.mark.live
def test_observe_a_missing_model_or_a_non_loopback_endpoint_exits_2(tmp_path: Path) -> None:
    missing = mbd("observe", str(tmp_path / "none.xml"), "--duration", "0")
    assert missing.returncode == 2 and len(missing.stderr.splitlines()) == 1
    model = tmp_path / "ok.xml"
    model.write_text(MODEL.format(observers=""))
    remote = mbd("observe", str(model), "--connect", "tcp/10.0.0.1:7447", "--duration", "0")
    assert remote.returncode == 2
    assert remote.stderr.strip() == (
        "--connect: endpoint tcp/10.0.0.1:7447 is not on loopback and plain tcp/ is refused there: "
        "use tls/ with a security file (mbd security init DIR)"
    )


def test_observe_text_lines_name_time_atom_and_value() -> None:
    assert format_change(Change(1.5, "correct(tick)", False), "text") == "   1.500  correct(tick)  false"
    assert format_change(Change(2.0, "obs_move(v)", None), "text") == "   2.000  obs_move(v)  unknown"
    assert format_change(Change(1.23, "correct(tick)", False), "json") == (
        '{"at": 1.23, "atom": "correct(tick)", "value": false}'
    )


def _modules() -> list[str]:
    return sorted(f"mbd.observers.{path.stem}" for path in PACKAGE.glob("*.py") if path.stem != "__init__")


@pytest.mark.parametrize("name", _modules())
def test_observer_modules_declare_all_and_never_import_the_robot(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    for item in exported:
        assert hasattr(module, item), f"{name}.__all__ names {item!r}, which it lacks"
    tree = ast.parse(Path(module.__file__ or "").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        else:
            continue
        assert not any(n == "mbd.robot" or n.startswith("mbd.robot.") for n in names), f"{name} imports robot"


@pytest.mark.live
def test_mbd_never_imports_observers() -> None:
    code = "import sys, mbd, mbd.cli.main, mbd.models.reader; print(any(m == 'mbd.observers' or m.startswith('mbd.observers.') for m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == "False"
