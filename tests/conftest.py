"""Every test run keeps its state (the stack's own credentials) in a folder of its own, never the home."""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

_STATE: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    state = tempfile.mkdtemp(prefix="mbd-test-state-")
    _STATE.append(state)
    os.environ["XDG_STATE_HOME"] = state
    os.environ.pop("MBD_SECURITY", None)
    os.environ.pop("MBD_IDENTITY", None)


def pytest_unconfigure(config: pytest.Config) -> None:
    for state in _STATE:
        shutil.rmtree(state, ignore_errors=True)
