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
    (tmp_path / "test_sample.py").write_text(
        textwrap.dedent("""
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


        @pytest.fixture(scope="module")
        def listening():
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                yield s


        def test_unmarked_module_fixture(listening):
            pass


        @pytest.mark.live
        def test_marked_process():
            subprocess.run([sys.executable, "-c", "pass"], check=True)


        @pytest.mark.slow
        def test_heavy():
            pass
    """)
    )
    fast = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not live", "-rfE", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
    )
    assert "2 failed, 2 passed, 2 deselected, 1 error" in fast.stdout, fast.stdout[-3000:]
    assert "test_unmarked_process - " in fast.stdout and "mark it @pytest.mark.live" in fast.stdout
    assert "ERROR test_sample.py::test_unmarked_module_fixture" in fast.stdout  # a module's fixture too
    full = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=tmp_path,
    )
    assert "7 passed" in full.stdout, full.stdout[-3000:]  # the whole suite enforces nothing, runs the slow


def test_the_fast_loop_samples_and_the_full_suite_takes_everything(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    import tests.budget as budget

    items = list(range(54))
    try:
        monkeypatch.setenv("MBD_TESTS", "fast")
        fast = importlib.reload(budget)
        kept = fast.sample(items, 8)
        assert len(kept) == 8 and kept[0] == 0 and kept[-1] == 53 and kept == sorted(set(kept))
        assert fast.examples(300) == 30 and fast.examples(60) == 10 and fast.examples(5) == 5
        monkeypatch.setenv("MBD_TESTS", "full")
        full = importlib.reload(budget)
        assert full.sample(items, 8) == items and full.examples(300) == 300
    finally:
        monkeypatch.undo()
        importlib.reload(budget)
