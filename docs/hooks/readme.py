"""MkDocs hooks: the home page is the README, the changelog CHANGELOG.md, and the API
reference is generated from the packages' ``__all__``.

The README and the changelog live at the repository's root, where GitHub and PyPI
show them; the hook hands MkDocs a copy of each with the links rewritten for the site
(``docs/x.md`` is ``x.md`` there), so nothing is written twice.  Each reference page
lists every public name of its packages (``__all__``), each rendered by mkdocstrings
from its docstring: a name added to ``__all__`` is on the site without anyone editing
a page, and ``tests/test_docs_site.py`` fails on a public class or function without a
docstring.
"""

from __future__ import annotations

import atexit
import importlib
import pkgutil
import re
import shutil
import tempfile
from pathlib import Path
from types import FunctionType, ModuleType
from typing import Any

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]

#: The generated reference pages: file, title, introduction, packages.
REFERENCE = (
    (
        "reference/engine.md",
        "The engine",
        "`import mbd`: read a model, compile it, diagnose (docs/contracts.md sections 1-4).",
        ("mbd",),
    ),
    (
        "reference/supervision.md",
        "Supervision",
        "`mbd.supervision`: the supervisor's state machine, its loop, its events and the health verdict.",
        ("mbd.supervision",),
    ),
    (
        "reference/repair.md",
        "Repair",
        "`mbd.repair`: restart planning, the repair executor, its history and the process controls.",
        ("mbd.repair",),
    ),
    (
        "reference/systemd.md",
        "systemd",
        "`mbd.systemd`: sd_notify and the unit files of [Run it at boot](../systemd.md).",
        ("mbd.systemd", "mbd.systemd.units"),
    ),
)


def installed_layout() -> Path:
    """A folder where ``mbd/`` holds the engine's modules and the folders as installed.

    setup.py installs ``observers/`` and ``robot/`` as ``mbd.observers`` and ``mbd.robot``;
    mkdocstrings reads the source statically and knows no ``package_dir``, so it reads this
    tree of symbolic links (removed when the build ends).
    """
    tree = Path(tempfile.mkdtemp(prefix="mbd-docs-"))
    atexit.register(shutil.rmtree, tree, ignore_errors=True)
    (tree / "mbd").mkdir()
    for entry in (ROOT / "mbd").iterdir():
        if entry.name != "__pycache__":
            (tree / "mbd" / entry.name).symlink_to(entry)
    for folder in ("observers", "robot", "sam_models"):
        (tree / "mbd" / folder).symlink_to(ROOT / folder)
    return tree


@event_priority(100)  # before mkdocstrings reads its handler's paths
def on_config(config: Any) -> Any:
    handlers = config["plugins"]["mkdocstrings"].config["handlers"]
    handlers.setdefault("python", {})["paths"] = [str(installed_layout())]
    return config


def _for_the_site(text: str) -> str:
    text = re.sub(r"\]\(docs/", "](", text)
    return text.replace("](CHANGELOG.md)", "](changelog.md)")


def _defining_module(package: ModuleType, name: str) -> str:
    """Where ``package.name`` is defined: its ``__module__``, else the submodule whose ``__all__`` names it."""
    value = getattr(package, name)
    if isinstance(value, (type, FunctionType)):
        return str(value.__module__)
    if name in vars(package) and not hasattr(package, "__path__"):
        return package.__name__
    for found in pkgutil.iter_modules(getattr(package, "__path__", [])):
        module = importlib.import_module(f"{package.__name__}.{found.name}")
        if name in getattr(module, "__all__", ()):
            return module.__name__
    return package.__name__


def public_names(package_name: str) -> list[tuple[str, str]]:
    """``(name, defining module)`` for every name in the package's ``__all__``."""
    package = importlib.import_module(package_name)
    return [(name, _defining_module(package, name)) for name in package.__all__]


def reference_page(title: str, introduction: str, packages: tuple[str, ...]) -> str:
    lines = [f"# {title}", "", introduction, ""]
    for package in packages:
        for name, module in public_names(package):
            lines += [f"::: {module}.{name}", "    options:", "      show_root_full_path: false", ""]
    return "\n".join(lines)


def on_files(files: Files, config: Any) -> Files:
    for name, source in (("index.md", "README.md"), ("changelog.md", "CHANGELOG.md")):
        text = (ROOT / source).read_text(encoding="utf-8")
        files.append(File.generated(config, name, content=_for_the_site(text)))
    for path, title, introduction, packages in REFERENCE:
        files.append(File.generated(config, path, content=reference_page(title, introduction, packages)))
    return files
