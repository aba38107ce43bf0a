"""The fast loop: ``python -m pytest -m "not live"`` runs every test that starts no process and
opens no network session, and in it a test that does so without the ``live`` marker fails
(the guard in tests/conftest.py)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.live
@pytest.mark.timeout(300)
def test_an_unmarked_test_that_starts_a_process_fails_in_the_fast_subset(tmp_path: Path) -> None:
    (tmp_path / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    (tmp_path / "test_sample.py").write_text(textwrap.dedent('''
        import socket
        import subprocess
        import sys

        import pytest


        def test_pure():
            assert 1 + 1 == 2


        def test_unmarked_process():
            subprocess.run([sys.executable, "-c", "pass"], check=True)


        def test_unmarked_socket():
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))


        def test_unix_sockets_are_no_network():
            with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as s:
                s.bind(b"\\0mbd-fast-subset-probe")


        @pytest.mark.live
        def test_marked_process():
            subprocess.run([sys.executable, "-c", "pass"], check=True)
    '''))
    fast = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not live",
                           "-rf", str(tmp_path)], capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert "2 failed, 2 passed, 1 deselected" in fast.stdout, fast.stdout[-3000:]
    assert "test_unmarked_process - " in fast.stdout and "mark it @pytest.mark.live" in fast.stdout
    full = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                          capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert "5 passed" in full.stdout, full.stdout[-3000:]  # the whole suite enforces nothing
