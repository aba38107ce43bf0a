"""A history that cannot be written never stops repairs: the entry is kept in memory, said once,
no torn line is left; the file is private (0600) and never written through a symbolic link."""

from __future__ import annotations

import resource
import stat
from pathlib import Path
from typing import Iterator

import pytest

from mbd.errors import RepairError
from mbd.repair.history import RepairHistory


@pytest.fixture
def file_size_limit() -> Iterator[None]:
    before = resource.getrlimit(resource.RLIMIT_FSIZE)
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, before)


def test_entries_past_the_file_size_limit_live_in_memory_and_are_said_once(
    tmp_path: Path, file_size_limit: None
) -> None:
    path = tmp_path / "history.json"
    said: list[str] = []
    history = RepairHistory(path, fsync=False)
    history.on_failure = said.append
    history.record(("CAN",), 1.0, "repaired")
    size = path.stat().st_size
    resource.setrlimit(resource.RLIMIT_FSIZE, (size + 10, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    history.begin("a2", ("MO",), ("MO",), ("MO",), 2.0, 2.0)
    history.record(("MO",), 2.0, "repaired")
    assert path.stat().st_size == size
    assert [e.restart_set for e in history.attempts()][-1] == ("MO",)  # known to this process all the same
    assert history.was_tried(("MO",))
    assert len(said) == 1 and said[0].startswith(str(path))
    resource.setrlimit(resource.RLIMIT_FSIZE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    history.mark_recovered(3.0)
    assert said[-1] == "" and history.failure == ""
    assert [e.kind for e in RepairHistory(path).entries] == ["attempt", "recovered"]


def test_the_history_is_created_private_and_never_through_a_link(tmp_path: Path) -> None:
    path = tmp_path / "history.json"
    RepairHistory(path, fsync=False).record(("CAN",), 1.0, "repaired")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "missing.json")
    with pytest.raises(RepairError, match="symbolic link"):
        RepairHistory(link)
    assert not (tmp_path / "missing.json").exists()
