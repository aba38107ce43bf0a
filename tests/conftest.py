"""Every test run keeps its state (the stack's own credentials) in a folder of its own, never the home.

The marker ``live`` is on every test that starts a process or opens a network session (a Zenoh
session, a socket on an IP address). ``python -m pytest -m "not live"`` is the fast subset; in
it a test that starts anything without the marker fails at once, naming the marker, so a new
live test cannot slip into the fast loop unnoticed (``tests/test_fast_subset.py`` runs it).

The fast subset is also the fast loop (``tests/budget.py``): hypothesis runs its ``fast``
profile (few examples), scenario catalogs are sampled, and the tests marked ``slow``
(exhaustive checks over whole catalogs, large inputs) are deselected unless the ``-m`` expression names
``slow``.  ``MBD_TESTS=full`` keeps the fast subset at the full suite's thoroughness.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
from typing import Any, Generator, Iterator

import pytest

_STATE: list[str] = []


def _fast_loop(config: pytest.Config) -> bool:
    return "not live" in (config.getoption("markexpr", "") or "")


def _warm_font_cache() -> None:
    """matplotlib lists the system's fonts with ``fc-list`` (a process) the first time it is
    imported on a machine; the fast subset refuses processes in a test, so the timeline
    tests would fail on a new machine with fontconfig.  Built here, before any test, once."""
    try:
        import matplotlib.font_manager  # noqa: F401  (the cache is read, or written once)
    except ImportError:  # the extra is not installed: the timeline tests say so themselves
        pass


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "live: starts a process or opens a network session (not in the fast subset)")
    config.addinivalue_line("markers", "slow: heavy, an exhaustive check or a large input (not in the fast loop)")
    if _fast_loop(config):
        os.environ.setdefault("MBD_TESTS", "fast")
        _warm_font_cache()
    from hypothesis import settings

    settings.register_profile("fast", max_examples=10)
    if os.environ.get("MBD_TESTS") == "fast" and not config.getoption("hypothesis_profile", None):
        settings.load_profile("fast")
    state = tempfile.mkdtemp(prefix="mbd-test-state-")
    _STATE.append(state)
    os.environ["XDG_STATE_HOME"] = state
    os.environ.pop("MBD_SECURITY", None)
    os.environ.pop("MBD_IDENTITY", None)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The fast loop leaves out the ``slow`` tests (unless the ``-m`` expression names them)."""
    if os.environ.get("MBD_TESTS") != "fast" or "slow" in (config.getoption("markexpr", "") or ""):
        return
    slow = [item for item in items if item.get_closest_marker("slow")]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if not item.get_closest_marker("slow")]


def pytest_unconfigure(config: pytest.Config) -> None:
    for state in _STATE:
        shutil.rmtree(state, ignore_errors=True)


def _process_settings() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k.startswith(("MBD_", "ROS_", "ZENOH_")) or k == "XDG_STATE_HOME"}


@pytest.fixture(autouse=True)
def _settings_never_leak_into_the_next_test() -> Iterator[None]:
    """What a test sets for "this process and its children" (``use_security_file``, ``use_namespace``:
    ``MBD_*`` variables) is undone after it, so no later test runs another test's stack settings."""
    before = _process_settings()
    yield
    for name in set(_process_settings()) - set(before):
        del os.environ[name]
    os.environ.update(before)


class LiveWithoutMarker(AssertionError):
    """A test outside the ``live`` marker started a process or opened a network session."""


def _refuse(what: str) -> Any:
    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise LiveWithoutMarker(f"this test {what}: mark it @pytest.mark.live (or the module's pytestmark)")

    return refuse


def _guarded_socket_call(original: Any, what: str) -> Any:
    def call(self: socket.socket, *args: Any, **kwargs: Any) -> Any:
        if self.family in (socket.AF_INET, socket.AF_INET6):
            raise LiveWithoutMarker(f"this test {what}: mark it @pytest.mark.live (or the module's pytestmark)")
        return original(self, *args, **kwargs)

    return call


def _start_nothing() -> pytest.MonkeyPatch:
    """Starting a process, a network connection or a Zenoh session raises, until undone."""
    patch = pytest.MonkeyPatch()
    patch.setattr(subprocess.Popen, "__init__", _refuse("starts a process"))
    patch.setattr(os, "fork", _refuse("forks a process"))
    patch.setattr(os, "posix_spawn", _refuse("starts a process"))
    patch.setattr(socket.socket, "connect", _guarded_socket_call(socket.socket.connect, "opens a network connection"))
    patch.setattr(socket.socket, "bind", _guarded_socket_call(socket.socket.bind, "listens on a network address"))
    try:
        import zenoh

        patch.setattr(zenoh, "open", _refuse("opens a Zenoh session"))
    except ImportError:  # pragma: no cover - zenoh is a dependency
        pass
    return patch


def _guarded(item: pytest.Item) -> bool:
    return _fast_loop(item.config) and item.get_closest_marker("live") is None


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item) -> Generator[None, object, object]:
    """In the fast subset, a test without the ``live`` marker may not start anything, in its
    own body or in any fixture it uses (a module's or a session's fixture included: they are
    set up within the first test that needs them)."""
    if not _guarded(item):
        return (yield)
    patch = _start_nothing()
    try:
        return (yield)
    finally:
        patch.undo()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Generator[None, object, object]:
    if not _guarded(item):
        return (yield)
    patch = _start_nothing()
    try:
        return (yield)
    finally:
        patch.undo()
