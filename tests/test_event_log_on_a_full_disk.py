"""The event log is best effort: a write that fails (``ulimit -f``, a full disk) never stops the
supervisor, is said once, leaves no torn line, and the file is written again once it can be.
Its file is private (0600) and never written through a symbolic link."""

from __future__ import annotations

import os
import resource
import stat
from pathlib import Path
from typing import Iterator

import pytest

import mbd.events
from mbd.errors import UsageError
from mbd.events import EventLog, Recovered, Started, read_events


@pytest.fixture
def file_size_limit() -> Iterator[None]:
    """Lets the test lower RLIMIT_FSIZE (Python ignores SIGXFSZ: writes fail with EFBIG); restored after."""
    before = resource.getrlimit(resource.RLIMIT_FSIZE)
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, before)


def test_a_write_past_the_file_size_limit_is_dropped_said_once_and_written_again_later(
    tmp_path: Path,
    file_size_limit: None,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(mbd.events, "RETRY_SECONDS", 0.0)
    path = tmp_path / "events.jsonl"
    seen: list[object] = []
    log = EventLog(path)
    log.subscribe(seen.append)
    log.append(Started(1.0, model="m"))
    size = path.stat().st_size
    resource.setrlimit(resource.RLIMIT_FSIZE, (size + 10, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    for n in range(5):
        log.append(Recovered(2.0 + n))  # each line is more than 10 bytes: none fits
    assert path.stat().st_size == size  # nothing torn left behind
    assert log.dropping.startswith(str(path))
    assert len(log) == 6 and len(seen) == 6  # in memory and to the listeners all the same
    said = capsys.readouterr().err
    assert said.count("events are not written") == 1
    resource.setrlimit(resource.RLIMIT_FSIZE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    log.append(Recovered(9.0))
    assert log.dropping == ""
    assert [e.at for e in read_events(path)] == [1.0, 9.0]
    assert "written to" in capsys.readouterr().err
    log.close()


def test_an_event_file_that_cannot_be_opened_at_start_is_no_failure(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    path = folder / "events.jsonl"
    path.write_text("")
    path.chmod(0o000)
    os.chmod(folder, 0o500)
    try:
        if os.access(path, os.W_OK):  # root ignores modes: a folder that is a file cannot hold it either
            path = tmp_path / "a-file" / "events.jsonl"
            (tmp_path / "a-file").write_text("")
        log = EventLog(path)
        log.append(Started(1.0))
        assert log.dropping and len(log) == 1
    finally:
        os.chmod(folder, 0o700)


def test_the_event_file_is_created_private_and_never_through_a_link(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    with EventLog(path) as log:
        log.append(Started(1.0))
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    target = tmp_path / "elsewhere"
    for link, exists in ((tmp_path / "dangling.jsonl", False), (tmp_path / "linked.jsonl", True)):
        if exists:
            target.write_text("")
        link.symlink_to(target)
        with pytest.raises(UsageError, match="symbolic link"):
            EventLog(link)
    assert target.read_text() == ""
