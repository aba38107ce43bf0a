"""Trimming the heap after start-up (mbd/supervision/memory.py)."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.live  # every test here starts a process or opens a network session


def test_freed_start_up_memory_goes_back_to_the_system() -> None:
    probe = (
        "import psutil\nfrom mbd.supervision.memory import release_free_memory\n"
        "junk = [bytes(4000) for _ in range(10_000)]\nkept = junk[::50]\ndel junk\n"
        "before = psutil.Process().memory_info().rss\ntrimmed = release_free_memory()\n"
        "after = psutil.Process().memory_info().rss\nprint(trimmed, before - after)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    trimmed, released = out.stdout.split()
    assert trimmed == "True"
    assert int(released) > 10 * 2**20  # most of the 40 MB freed between the blocks kept
