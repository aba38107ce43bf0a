"""The package boundaries of ARCHITECTURE.md and the public API."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from collections import Counter
from pathlib import Path

import networkx as nx
import pytest

import mbd

ROOT = Path(__file__).resolve().parents[1]


#: The folders installed under ``mbd`` (setup.py maps them onto ``mbd.observers`` and so on): the
#: boundary rule of ARCHITECTURE.md is by folder.
FOLDERS = ("observers", "robot", "sam_models")


def folder_name(module: str) -> str:
    """A module's name as its source folder says it: ``mbd.robot.keys`` -> ``robot.keys``."""
    parts = module.split(".")
    return ".".join(parts[1:]) if parts[0] == "mbd" and len(parts) > 1 and parts[1] in FOLDERS else module


def imported_top_levels(package: str) -> dict[str, set[str]]:
    """For every module of a folder, the folders (or other top-level names) it imports from."""
    found: dict[str, set[str]] = {}
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        names: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(folder_name(alias.name).split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(folder_name(node.module).split(".")[0])
        found[str(path.relative_to(ROOT))] = names
    return found


def test_the_folders_are_imported_only_under_mbd() -> None:
    """``import robot`` would be Robot Framework's: the code, tests and benchmarks say ``mbd.robot``."""
    offenders = []
    for folder in ("mbd", *FOLDERS, "tests", "bench", "examples"):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    bare = [a.name for a in node.names if a.name.split(".")[0] in FOLDERS]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    bare = [node.module] if node.module.split(".")[0] in FOLDERS else []
                else:
                    continue
                offenders += [f"{path.relative_to(ROOT)}:{node.lineno}: {name}" for name in bare]
    assert offenders == []


def type_check_tree(tmp: Path) -> Path:
    """A folder where ``mbd/`` holds the engine's modules and the folders as installed (symbolic
    links), beside ``tests/``.

    mypy has no notion of setuptools' ``package_dir``: checked from the source tree it would name
    ``robot/keys.py`` ``robot.keys``, and every ``mbd.robot`` import would be missing.
    """
    tree = tmp / "mbd"
    tree.mkdir()
    for entry in (ROOT / "mbd").iterdir():
        if entry.name != "__pycache__":
            (tree / entry.name).symlink_to(entry)
    for folder in ("observers", "robot"):
        (tree / folder).symlink_to(ROOT / folder)
    (tmp / "tests").symlink_to(ROOT / "tests")
    return tmp


def test_the_engine_imports_neither_observers_nor_robot() -> None:
    offenders = {
        f: n & {"observers", "robot"} for f, n in imported_top_levels("mbd").items() if n & {"observers", "robot"}
    }
    assert offenders == {}


def test_observers_never_import_the_robot() -> None:
    offenders = {f: n for f, n in imported_top_levels("observers").items() if "robot" in n}
    assert offenders == {}


#: The engine's packages and top-level modules, lowest first: each imports only those before it
#: (imports under ``TYPE_CHECKING`` and inside functions count too).  A new package takes its
#: place here.
ENGINE_LAYERS = (
    "errors",
    "lazy",
    "entry_points",
    "extras",
    "systemd",
    "library",
    "formats",
    "logic",
    "models",
    "provers",
    "circuits",
    "ranking",
    "search",
    "explain",
    "namespace",
    "events",
    "rpc",
    "security",
    "repair",
    "health",
    "supervision",
    "web",
    "cli",
    "fleet",
    "testing",
    "__main__",
)


def _module_name(path: Path) -> list[str]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def package_imports(top: str) -> dict[tuple[str, str], set[str]]:
    """Each import from one package (or top-level module) of ``top`` to another, with where it is:
    ``{(importer, imported): {"file:line", ...}}``."""
    found: dict[tuple[str, str], set[str]] = {}
    for path in sorted((ROOT / top).rglob("*.py")):
        module = _module_name(path)
        if len(module) < 2:
            continue  # the top package's own __init__ re-exports everything
        package = module if path.name == "__init__.py" else module[:-1]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                parts = folder_name(target).split(".")
                if parts[0] != top or len(parts) < 2 or parts[1] == module[1]:
                    continue
                if (ROOT / top / parts[1]).is_dir() or (ROOT / top / f"{parts[1]}.py").is_file():
                    where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', 0)}"
                    found.setdefault((module[1], parts[1]), set()).add(where)
    return found


def test_every_engine_package_has_its_place_in_the_layers() -> None:
    present = {
        p.stem
        for p in (ROOT / "mbd").iterdir()
        if (p.is_dir() and (p / "__init__.py").is_file()) or (p.suffix == ".py" and p.stem != "__init__")
    }
    present |= {p.name for p in (ROOT / "mbd").iterdir() if p.is_dir() and any(p.iterdir()) and p.name != "__pycache__"}
    assert sorted(present - set(ENGINE_LAYERS)) == []
    assert len(set(ENGINE_LAYERS)) == len(ENGINE_LAYERS)


def test_no_engine_package_imports_one_above_it() -> None:
    rank = {name: i for i, name in enumerate(ENGINE_LAYERS)}
    upward = {
        f"{importer} -> {imported}": sorted(where)
        for (importer, imported), where in package_imports("mbd").items()
        if rank.get(imported, len(rank)) > rank.get(importer, -1)
    }
    assert upward == {}


@pytest.mark.parametrize("top", ["observers", "robot"])
def test_no_import_cycle_between_the_packages_of(top: str) -> None:
    graph = nx.DiGraph(list(package_imports(top)))
    cycles = [" -> ".join(c) for c in nx.simple_cycles(graph)]
    assert cycles == []


def test_every_public_name_is_exported_once_and_exists() -> None:
    counts = Counter(mbd.__all__)
    assert [name for name, n in counts.items() if n > 1] == []
    for name in mbd.__all__:
        assert getattr(mbd, name) is not None


def test_every_engine_module_declares_all() -> None:
    missing = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "mbd").rglob("*.py")
        if p.name not in ("__init__.py", "__main__.py") and "__all__" not in p.read_text()
    ]
    assert missing == []


#: Errors mypy still finds in the tests' bodies (checked strictly, pyproject.toml's
#: ``tests.*`` section): a ceiling that only falls.
MAX_TEST_TYPE_ERRORS = 0  # none left: the tests type check as strictly as the code


@pytest.mark.live
@pytest.mark.timeout(900)
def test_the_three_packages_and_the_tests_type_check_strictly(tmp_path: Path) -> None:
    if importlib.util.find_spec("mypy") is None:  # a dev dependency: missing is a failure, never a skip
        pytest.fail("mypy is missing: pip install -e '.[dev]'")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--no-incremental",
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "mbd",
            "tests",
        ],
        cwd=type_check_tree(tmp_path),
        capture_output=True,
        text=True,
        timeout=880,
    )
    errors = [line for line in done.stdout.splitlines() if ": error:" in line]
    in_code = [line for line in errors if not line.startswith("tests")]
    in_tests = [line for line in errors if line.startswith("tests")]
    assert in_code == [], done.stdout[-4000:]
    assert len(in_tests) <= MAX_TEST_TYPE_ERRORS, "\n".join(in_tests[-60:])
    assert errors or done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
