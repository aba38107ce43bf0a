"""The package boundaries of ARCHITECTURE.md and the public API."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

import mbd

ROOT = Path(__file__).resolve().parents[1]


def imported_top_levels(package: str) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        names: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


def test_the_engine_imports_neither_observers_nor_robot() -> None:
    offenders = {f: n & {"observers", "robot"} for f, n in imported_top_levels("mbd").items() if n & {"observers", "robot"}}
    assert offenders == {}


def test_observers_never_import_the_robot() -> None:
    offenders = {f: n for f, n in imported_top_levels("observers").items() if "robot" in n}
    assert offenders == {}


def test_every_public_name_is_exported_once_and_exists() -> None:
    counts = Counter(mbd.__all__)
    assert [name for name, n in counts.items() if n > 1] == []
    for name in mbd.__all__:
        assert getattr(mbd, name) is not None


def test_every_engine_module_declares_all() -> None:
    missing = [
        str(p.relative_to(ROOT)) for p in (ROOT / "mbd").rglob("*.py")
        if p.name not in ("__init__.py", "__main__.py") and "__all__" not in p.read_text()
    ]
    assert missing == []


@pytest.mark.live
@pytest.mark.timeout(600)
def test_the_three_packages_type_check_strictly() -> None:
    if importlib.util.find_spec("mypy") is None:  # a dev dependency: missing is a failure, never a skip
        pytest.fail("mypy is missing: pip install -e '.[dev]'")
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", "mbd", "observers", "robot"],
        cwd=ROOT, capture_output=True, text=True, timeout=580,
    )
    assert done.returncode == 0, done.stdout[-4000:]
