"""The repair package's public names: each exported once, each module with __all__, no robot imports."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import mbd.repair


def test_every_public_name_is_exported_once_and_documented():
    names = mbd.repair.__all__
    assert len(names) == len(set(names))
    for name in names:
        assert getattr(mbd.repair, name).__doc__, name


def test_every_repair_module_declares_all_and_imports_neither_observers_nor_robot():
    folder = Path(mbd.repair.__file__).parent
    for info in pkgutil.iter_modules([str(folder)]):
        module = importlib.import_module(f"mbd.repair.{info.name}")
        assert hasattr(module, "__all__"), info.name
        tree = ast.parse((folder / f"{info.name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert node.module.split(".")[0] not in ("observers", "robot"), info.name
            if isinstance(node, ast.Import):
                for alias in node.names:
                    assert alias.name.split(".")[0] not in ("observers", "robot"), info.name
