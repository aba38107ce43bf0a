"""The tree is clean under ruff: its lint rules and its formatter (configured in pyproject.toml)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.live  # runs ruff as a child process


def _ruff(*argv: str) -> subprocess.CompletedProcess[str]:
    if importlib.util.find_spec("ruff") is None:  # a dev dependency: missing is a failure, never a skip
        pytest.fail("ruff is missing: pip install -e '.[dev]'")
    return subprocess.run([sys.executable, "-m", "ruff", *argv], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_tree_passes_ruffs_lint_rules() -> None:
    done = _ruff("check", "--no-cache", "--output-format", "concise", ".")
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]


def test_the_tree_is_formatted_as_ruff_format_writes_it() -> None:
    done = _ruff("format", "--no-cache", "--check", ".")
    assert done.returncode == 0, "run `ruff format .`:\n" + done.stdout[-4000:] + done.stderr[-2000:]
