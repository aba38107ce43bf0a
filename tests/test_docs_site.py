"""The documentation site builds with ``mkdocs build --strict`` (a broken link, a missing
page or a reference that does not resolve fails), every public name has a docstring to show,
and the README's library example runs as written."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = ("mbd", "mbd.supervision", "mbd.repair", "mbd.systemd")


@pytest.mark.live
@pytest.mark.timeout(600)
def test_the_site_builds_strictly(tmp_path: Path) -> None:
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None:
        pytest.fail("mkdocs is missing: pip install -e '.[dev]' (mkdocs, mkdocs-material, mkdocstrings[python])")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=540,
        env=env,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    engine = (tmp_path / "site" / "reference" / "engine" / "index.html").read_text(encoding="utf-8")
    for name in ("Diagnoser", "load_model", "MbdError"):
        assert 'id="mbd.' in engine and name in engine
    home = (tmp_path / "site" / "index.html").read_text(encoding="utf-8")
    assert 'href="contracts/' in home  # the README's docs/ links, rewritten for the site


@pytest.mark.parametrize("package", PUBLIC)
def test_every_public_class_and_function_has_a_docstring(package: str) -> None:
    module = importlib.import_module(package)
    missing = []
    for name in module.__all__:
        value = getattr(module, name)
        if (inspect.isclass(value) or inspect.isfunction(value)) and not (value.__doc__ or "").strip():
            missing.append(name)
    assert missing == [], f"{package}: public names without a docstring: {missing}"


def test_the_readme_library_example_runs_and_says_what_it_prints() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## As a library\n\n```python\n(.*?)```", text, re.S)
    assert block is not None
    namespace: dict[str, object] = {}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for line in block.group(1).splitlines():
            code, _, comment = line.partition("#")
            if not code.strip():
                continue
            tree = ast.parse(code.strip())
            if isinstance(tree.body[0], ast.Expr) and re.match(r"\s*[\[{(\d'\"]", comment):
                value = eval(compile(ast.Expression(tree.body[0].value), "README", "eval"), namespace)
                expected = ast.literal_eval(re.match(r"\s*(\S+)", comment).group(1))  # type: ignore[union-attr]
                assert value == expected, line
            else:
                exec(compile(tree, "README", "exec"), namespace)
    finally:
        os.chdir(cwd)
