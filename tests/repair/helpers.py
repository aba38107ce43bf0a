"""Helpers of the repair tests: the seed's Figure 6.4 robot as a Model built in Python, child scripts."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

from mbd.models.model import Component, Dependency, Location, Model

FIGURE_6_4 = ("LASER", "CAN", "OT", "GL", "MO", "SO", "KI", "WM", "BE", "PL")
#: (component, on, strength): restarting ``on`` restarts ``component`` when strong.
FIGURE_6_4_DEPENDENCIES = (  # as sam_models/robot.xml declares them
    ("MO", "CAN", "strong"),
    ("SO", "CAN", "strong"),
    ("KI", "CAN", "strong"),
    ("BE", "MO", "strong"),
    ("BE", "KI", "strong"),
    ("GL", "LASER", "strong"),
    ("BE", "GL", "strong"),
    ("WM", "OT", "weak"),
    ("WM", "GL", "weak"),
    ("WM", "MO", "weak"),
    ("WM", "SO", "weak"),
    ("BE", "WM", "weak"),
    ("PL", "WM", "weak"),
    ("PL", "BE", "weak"),
)


def make_model(names, dependencies, source: str = "test.xml") -> Model:
    """A SAM with these components and (component, on, strength) dependencies."""
    model = Model(name="test", source=source)
    for i, name in enumerate(names):
        model.components[name] = Component(name=name, processes=1, location=Location(source, i + 2))
    for j, (component, on, strength) in enumerate(dependencies):
        model.dependencies.append(Dependency(component, on, strength, Location(source, 100 + j)))
    return model


def figure_6_4() -> Model:
    """The robot of the seed's Figure 6.4 (the dependencies the seed's experiments imply)."""
    return make_model(FIGURE_6_4, FIGURE_6_4_DEPENDENCIES, "robot.xml")


def script(tmp_path: Path, name: str, body: str) -> tuple[str, ...]:
    """Write a small Python child program; the argv that runs it."""
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(body))
    return (sys.executable, str(path))


def gone(pid: int, within: float = 2.0) -> bool:
    """Whether the process is dead: no longer there, or a zombie that init (not we) will reap."""
    import os
    import time

    import psutil

    deadline = time.monotonic() + within
    while True:
        try:
            proc = psutil.Process(pid)
            if proc.status() == psutil.STATUS_ZOMBIE and proc.ppid() != os.getpid():
                return True
        except psutil.NoSuchProcess:
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.02)
