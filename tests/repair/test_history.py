"""The persistent repair history: what was tried survives a supervisor restart and a crash mid-write."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from mbd.errors import RepairError
from mbd.repair import RepairHistory


def test_history_survives_a_supervisor_restart(tmp_path):
    path = tmp_path / "history.json"
    first = RepairHistory(path)
    first.record(["MO", "BE"], 12.5, "failed", "MO did not come up")
    second = RepairHistory(path)
    (entry,) = second.attempts()
    assert entry.restart_set == ("BE", "MO") and entry.outcome == "failed" and entry.at == 12.5
    assert second.was_tried(["BE", "MO"]) and not second.was_tried(["MO"])


def test_recovered_entry_closes_the_episode(tmp_path):
    history = RepairHistory(tmp_path / "h.json")
    history.record(["WM"], 1.0, "repaired")
    history.mark_recovered(2.0)
    history.record(["GL"], 3.0, "failed")
    assert history.tried_sets() == frozenset({frozenset({"GL"})})
    assert len(RepairHistory(tmp_path / "h.json").entries) == 3


def test_short_form_lists_the_restart_sets_tried(tmp_path):
    path = tmp_path / "h.json"
    path.write_text('[["MO", "BE"], ["WM"]]')
    history = RepairHistory(path)
    assert history.tried_sets() == frozenset({frozenset({"BE", "MO"}), frozenset({"WM"})})
    assert [e.outcome for e in history.attempts()] == ["failed", "failed"]


def test_missing_file_is_an_empty_history(tmp_path):
    assert RepairHistory(tmp_path / "none.json").entries == ()


@pytest.mark.parametrize(
    "text, message",
    [
        ("{not json", "history is not JSON"),
        ('{"entries": 3}', "list 'entries'"),
        ('{"format": 9, "entries": []}', "format 9"),
        ('{"entries": [{"kind": "attempt", "restart_set": "MO"}]}', "entry 1: 'restart_set'"),
        ('{"entries": [{"kind": "attempt", "restart_set": ["MO"], "outcome": "great"}]}', "unknown outcome"),
        ('{"entries": [{"kind": "party"}]}', "unknown kind"),
    ],
)
def test_a_file_that_is_not_a_history_is_a_repair_error_naming_it(tmp_path, text, message):
    path = tmp_path / "h.json"
    path.write_text(text)
    with pytest.raises(RepairError) as caught:
        RepairHistory(path)
    assert str(caught.value).startswith(str(path)) and message in str(caught.value)


def test_a_partial_temp_file_left_by_a_crash_is_ignored(tmp_path):
    path = tmp_path / "history.json"
    RepairHistory(path).record(["MO"], 1.0, "repaired")
    stale = tmp_path / ".history.json.abc123.tmp"
    stale.write_text('{"format": 1, "entries": [{"kind": "att')  # what a crash mid-write leaves
    old = time.time() - 3600
    os.utime(stale, (old, old))
    history = RepairHistory(path)
    assert [e.restart_set for e in history.attempts()] == [("MO",)]
    history.record(["WM"], 2.0, "repaired")
    assert not stale.exists()  # cleaned up by the next write
    assert len(json.loads(path.read_text())["entries"]) == 2


WRITER = textwrap.dedent(
    """
    import sys
    from mbd.repair import RepairHistory
    history = RepairHistory(sys.argv[1])
    names = ["C%03d" % i for i in range(200)]  # large entries make each write take a while
    i = 0
    print("go", flush=True)
    while True:
        history.record(names, float(i), "failed", "x" * 2000)
        i += 1
    """
)


def test_history_file_is_never_half_written_when_the_writer_is_killed_mid_write(tmp_path):
    path = tmp_path / "history.json"
    counts = []
    leftovers = 0
    for round_ in range(6):
        writer = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE)
        try:
            assert writer.stdout is not None and writer.stdout.readline() == b"go\n"
            time.sleep(0.15 + 0.05 * round_)
        finally:
            writer.send_signal(signal.SIGKILL)
            writer.wait()
        text = path.read_text()
        json.loads(text)  # parses: never half-written
        assert text.endswith("\n")
        counts.append(len(RepairHistory(path).entries))
        leftovers += len(list(tmp_path.glob(".history.json.*.tmp")))
    print(f"entries after each kill: {counts}; temp files left by a kill mid-write: {leftovers}")
    assert counts == sorted(counts) and counts[-1] > counts[0]  # every round kept what the last one wrote
