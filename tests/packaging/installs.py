"""Fresh virtual environments holding an mbd built from the sources, for the packaging tests.

The dependencies come from the running environment (nothing is downloaded); mbd itself only
from what the test built.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

__all__ = ["Installed", "make_venv"]


class Installed:
    """A virtual environment holding mbd from the wheel, and a folder outside the clone."""

    def __init__(self, root: Path, venv: Path) -> None:
        self.venv = venv
        self.bin = venv / ("Scripts" if os.name == "nt" else "bin")
        self.python = self.bin / "python"
        self.elsewhere = root / "elsewhere"
        self.elsewhere.mkdir()
        self.env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        self.env["PATH"] = f"{self.bin}{os.pathsep}{self.env.get('PATH', '')}"
        self.env["XDG_STATE_HOME"] = str(root / "state")

    def run(self, *argv: str | os.PathLike[str], timeout: float = 60) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(a) for a in argv], cwd=self.elsewhere, env=self.env, capture_output=True, text=True, timeout=timeout
        )

    def shipped(self, name: str) -> Path:
        done = self.run(self.python, "-c", f"import mbd.sam_models as m; print(m.model_path({name!r}))")
        assert done.returncode == 0, done.stderr
        return Path(done.stdout.strip())


def make_venv(root: Path) -> Path:
    venv = root / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)], check=True, timeout=120
    )
    if sys.prefix != sys.base_prefix:
        # The dependencies live in this (virtual) environment: make them visible as
        # plain path entries.  Its .pth files are not run, so an editable mbd here
        # stays invisible; the new environment's own site-packages come first.
        purelib = Path(
            subprocess.run(
                [str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout.strip()
        )
        outer = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
        (purelib / "_mbd_test_dependencies.pth").write_text("\n".join(sorted(outer)) + "\n")
    return venv
