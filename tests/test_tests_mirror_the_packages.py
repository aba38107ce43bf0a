"""The test tree mirrors the code: the tests of ``mbd/X/`` are in ``tests/X/``, of ``observers`` in
``tests/observers``, of ``robot`` in ``tests/robot`` (its subpackages may have their own folder),
and the tests of mbd's top-level modules and of the whole project lie in ``tests/`` itself.

Every test folder is a package, so test modules import their helpers package-relative
(``from .helpers import ...``) and two folders may hold modules of the same name.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"

# Folders that test the project as a whole rather than one package.
WHOLE_PROJECT = {
    "fuzz": "every reader of every package, fed mutated input",
    "packaging": "the wheel, installed in a fresh environment",
}


def _folders() -> list[Path]:
    return sorted(p for p in TESTS.rglob("*") if p.is_dir() and p.name != "__pycache__" and not p.name.startswith("."))


def _is_package(path: Path) -> bool:
    return (path / "__init__.py").is_file()


def test_every_test_folder_is_a_package() -> None:
    assert [str(p.relative_to(ROOT)) for p in [TESTS, *_folders()] if not _is_package(p)] == []


def test_every_test_folder_is_named_after_the_package_it_tests() -> None:
    packages = {"observers", "robot"}
    packages |= {p.name for top in ("mbd", "robot") for p in (ROOT / top).iterdir() if _is_package(p)}
    strays = [
        p.name
        for p in TESTS.iterdir()
        if p.is_dir()
        and p.name != "__pycache__"
        and not p.name.startswith(".")
        and p.name not in packages
        and p.name not in WHOLE_PROJECT
    ]
    assert strays == []


def test_no_test_imports_a_helper_by_its_bare_name() -> None:
    helpers = {p.stem for p in TESTS.rglob("*.py")} - {"__init__", "conftest"}
    found = []
    for path in TESTS.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            found += [
                f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', 0)}: {name}"
                for name in names
                if name.split(".")[0] in helpers
            ]
    assert found == []
