"""Helpers of the discovery tests: a discovered model checked the way ``mbd validate`` checks it."""

from __future__ import annotations

import tempfile
from pathlib import Path

from mbd.models.model import Model
from mbd.models.reader import load_model
from mbd.observers.monitor import validate_observers


def load_text(text: str) -> Model:
    """Read, compile-check and validate the observers of a model given as text."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "discovered.xml"
        path.write_text(text, encoding="utf-8")
        model = load_model(path)
        validate_observers(model)
        return model
