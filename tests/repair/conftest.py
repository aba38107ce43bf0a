"""Fixtures of the repair tests."""

from __future__ import annotations

import pytest

from mbd.models.model import Model

from .helpers import figure_6_4


@pytest.fixture
def robot() -> Model:
    return figure_6_4()
