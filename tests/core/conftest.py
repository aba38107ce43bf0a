"""Shared fixtures for the core engine tests."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "sam_models"


@pytest.fixture
def models() -> Path:
    return MODELS
