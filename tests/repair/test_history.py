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
    stale.write_text('{"kind": "att')  # what a crash in the middle of a compaction leaves
    old = time.time() - 3600
    os.utime(stale, (old, old))
    history = RepairHistory(path)
    assert [e.restart_set for e in history.attempts()] == [("MO",)]
    history.record(["WM"], 2.0, "repaired")
    assert not stale.exists()  # cleaned up by the next reader or compaction
    assert len(path.read_text().splitlines()) == 2


def test_an_older_whole_file_history_is_read_and_converted_to_lines_on_the_next_append(tmp_path):
    path = tmp_path / "history.json"
    path.write_text(
        json.dumps(
            {"format": 1, "entries": [{"kind": "attempt", "restart_set": ["MO"], "at": 1.0, "outcome": "failed"}]},
            indent=1,
        )
    )
    history = RepairHistory(path)
    assert history.was_tried(["MO"])
    history.record(["WM"], 2.0, "repaired")
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert [line["restart_set"] for line in lines] == [["MO"], ["WM"]]
    assert RepairHistory(path).tried_sets() == {frozenset({"MO"}), frozenset({"WM"})}


def test_a_line_torn_by_a_crash_is_skipped_and_the_next_append_starts_a_new_line(tmp_path):
    path = tmp_path / "history.json"
    RepairHistory(path).record(["MO"], 1.0, "repaired")
    with open(path, "a") as handle:
        handle.write('{"kind":"attempt","restart_se')  # SIGKILL in the middle of a write
    history = RepairHistory(path)
    assert [e.restart_set for e in history.entries] == [("MO",)]
    history.record(["WM"], 2.0, "failed")
    assert [e.restart_set for e in RepairHistory(path).entries] == [("MO",), ("WM",)]


def test_a_begun_attempt_without_an_end_is_interrupted_and_counts_as_tried(tmp_path):
    path = tmp_path / "history.json"
    history = RepairHistory(path)
    history.begin("a1", ["BE", "MO"], ["BE", "MO"], ["MO", "BE"], 5.0)
    again = RepairHistory(path)
    entry = again.interrupted()
    assert entry is not None and entry.attempt == "a1" and entry.start_order == ("MO", "BE")
    assert again.was_tried(["BE", "MO"])
    again.record(["BE", "MO"], 6.0, "completed", attempt="a1", started=["MO", "BE"])
    assert RepairHistory(path).interrupted() is None
    assert [e.outcome for e in RepairHistory(path).attempts()] == ["completed"]


def test_the_file_is_compacted_past_its_size_bound_keeping_the_newest_entries(tmp_path):
    path = tmp_path / "history.json"
    history = RepairHistory(path, max_bytes=20_000, keep=50, fsync=False)
    history.begin("open", ["CAN"], ["CAN"], ["CAN"], 0.0)  # interrupted: survives every compaction
    for i in range(2000):
        history.record([f"C{i % 7}"], float(i), "failed", attempt=f"a{i}")
        assert path.stat().st_size <= 20_000 + 300
    reread = RepairHistory(path)
    assert [e.at for e in reread.entries[-50:]] == [float(i) for i in range(1950, 2000)]
    assert len(reread.entries) < 300  # the bound, not the 2,001 entries written
    interrupted = reread.interrupted()
    assert interrupted is not None and interrupted.attempt == "open"


APPENDER = textwrap.dedent(
    """
    import sys
    from mbd.repair import RepairHistory
    history = RepairHistory(sys.argv[1], max_bytes=int(sys.argv[4]), keep=100000)
    for i in range(int(sys.argv[3])):
        history.record([sys.argv[2]], float(i), "failed", attempt=sys.argv[2] + str(i))
    """
)


@pytest.mark.live
def test_two_writers_of_one_history_never_lose_an_entry(tmp_path):
    path = tmp_path / "history.json"
    writers = [
        subprocess.Popen([sys.executable, "-c", APPENDER, str(path), name, "150", str(10**9)]) for name in ("A", "B")
    ]
    for writer in writers:
        assert writer.wait(timeout=60) == 0
    ids = [e.attempt for e in RepairHistory(path).entries]
    assert sorted(ids) == sorted([f"A{i}" for i in range(150)] + [f"B{i}" for i in range(150)])


@pytest.mark.live
def test_two_writers_that_compact_never_lose_an_entry_the_bound_keeps(tmp_path):
    path = tmp_path / "history.json"
    writers = [
        subprocess.Popen([sys.executable, "-c", APPENDER, str(path), name, "150", "8000"]) for name in ("A", "B")
    ]
    for writer in writers:
        assert writer.wait(timeout=60) == 0
    history = RepairHistory(path)
    assert history.entries[-1].attempt in ("A149", "B149")
    for name in "AB":  # what the bound keeps of each writer is its newest entries, without a gap
        numbers = [int(e.attempt[1:]) for e in history.entries if e.attempt.startswith(name)]
        assert numbers == list(range(150 - len(numbers), 150))
    assert path.stat().st_size <= 8000 + 200


WRITER = textwrap.dedent(
    """
    import sys
    from mbd.repair import RepairHistory
    history = RepairHistory(sys.argv[1], max_bytes=300_000)
    names = ["C%03d" % i for i in range(200)]  # large entries make each write take a while
    i = 0
    print("go", flush=True)
    while True:
        history.record(names, float(i), "failed", "x" * 2000)
        i += 1
    """
)


@pytest.mark.live
def test_history_file_parses_after_the_writer_is_killed_mid_write(tmp_path):
    path = tmp_path / "history.json"
    counts = []
    for round_ in range(6):
        writer = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE)
        try:
            assert writer.stdout is not None and writer.stdout.readline() == b"go\n"
            time.sleep(0.15 + 0.05 * round_)
        finally:
            writer.send_signal(signal.SIGKILL)
            writer.wait()
        history = RepairHistory(path)  # parses: a torn last line is skipped
        counts.append(len(history.entries))
        assert all(e.kind == "attempt" and len(e.restart_set) == 200 for e in history.entries)
    print(f"entries after each kill: {counts}")
    assert all(c > 0 for c in counts) and path.stat().st_size < 300_000 + 10_000


def test_a_history_read_for_one_stack_sees_its_entries_only_and_an_acknowledgement_closes_its_episode(tmp_path):
    path = tmp_path / "history.json"
    path.write_text(
        json.dumps({"kind": "attempt", "restart_set": ["OLD"], "at": 1.0, "wall": 1.0, "outcome": "failed"}) + "\n"
    )  # an entry of an older file: no stack
    first, second = RepairHistory(path, stack="aaaa"), RepairHistory(path, stack="ns/bbbb")
    first.record(["MO"], at=2.0, outcome="failed")
    second.begin("x1", ["WM"], ["WM"], ["WM"], at=3.0)
    for history in (first, second):
        history.reload()
    assert first.tried_sets() == {frozenset({"MO"})} and first.interrupted() is None
    interrupted = second.interrupted()
    assert second.tried_sets() == {frozenset({"WM"})} and interrupted is not None and interrupted.attempt == "x1"
    everything = RepairHistory(path)
    assert everything.tried_sets() == {frozenset({"OLD"}), frozenset({"MO"}), frozenset({"WM"})}
    assert everything.stack_in_force() == "ns/bbbb"
    first.acknowledge(at=4.0, by="operator", detail="budget spent")
    first.record(["BE"], at=5.0, outcome="failed")
    again = RepairHistory(path, stack="aaaa")
    assert again.tried_sets() == {frozenset({"BE"})}
    assert [e.restart_set for e in again.since_acknowledged()] == [("BE",)]
    (ack,) = again.acknowledgements()
    assert (ack.by, ack.detail, ack.stack) == ("operator", "budget spent", "aaaa")
    assert len(RepairHistory(path).entries) == 5  # nothing deleted
    line = json.loads(path.read_text().splitlines()[-2])
    assert line == {
        "kind": "acknowledged",
        "at": 4.0,
        "wall": line["wall"],
        "stack": "aaaa",
        "by": "operator",
        "detail": "budget spent",
    }
