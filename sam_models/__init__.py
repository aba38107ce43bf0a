"""The models that ship with mbd, as package data.

Software architecture models of the seed's robot (Figure 6.4, Section 6.2:
``robot.xml``, ``robot_repair.xml``), the live robot stack (``msl.xml``), the
polybox (Section 6.1.2: ``polybox.xml``), the drive with vision or laser
(Section 7.3: ``drive_vision.xml``, ``drive_laser.xml``), and observation files
for them in ``obs/``.  :func:`model_path` finds one wherever the package is
installed (a wheel, an editable install or a source tree).
"""

from __future__ import annotations

import atexit
from contextlib import ExitStack
from importlib.resources import as_file, files
from pathlib import Path

__all__ = ["model_path", "names"]

_extracted = ExitStack()
atexit.register(_extracted.close)


def model_path(name: str) -> Path:
    """The file system path of the shipped file ``name`` (``"msl.xml"``, ``"obs/healthy.json"``).

    A package imported from a zip archive is extracted to a temporary file that
    lives as long as the process.
    """
    resource = files(__name__).joinpath(*name.split("/"))
    if not resource.is_file():
        raise FileNotFoundError(f"no shipped model file {name!r}")
    if isinstance(resource, Path):
        return resource
    return _extracted.enter_context(as_file(resource))


def names() -> list[str]:
    """The shipped model files (``*.xml``), sorted."""
    return sorted(entry.name for entry in files(__name__).iterdir() if entry.name.endswith(".xml"))
