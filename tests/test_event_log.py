"""The supervisor's event log: typed events, JSON lines round trip, bounds."""

from __future__ import annotations

from pathlib import Path

import pytest

from mbd.errors import ObservationError
from mbd.supervision import (
    EVENT_TYPES,
    Detection,
    Diagnosis,
    EventKind,
    EventLog,
    Repair,
    event_from_json,
    event_to_json,
    read_events,
)


def test_every_kind_has_one_event_class_and_round_trips() -> None:
    assert set(EVENT_TYPES) == set(EventKind)
    for kind, cls in EVENT_TYPES.items():
        event = cls(at=12.5)
        back = event_from_json(event_to_json(event))
        assert type(back) is cls and back.kind is kind and back.at == 12.5


def test_log_keeps_the_newest_events_and_writes_every_one(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    with EventLog(path, capacity=2) as log:
        log.append(Detection(1.0, observations={"correct(MotionDelta)": False}))
        log.append(Diagnosis(2.0, diagnoses=(("MO",),), seconds=0.0003))
        log.append(Repair(3.0, outcome="repaired", stopped=("BE", "MO"), started=("MO", "BE")))
        assert [e.kind for e in log] == [EventKind.DIAGNOSIS, EventKind.REPAIR]
        assert [e.at for e in log.events(EventKind.REPAIR)] == [3.0]
    events = read_events(path)
    assert [e.kind for e in events] == [EventKind.DETECTION, EventKind.DIAGNOSIS, EventKind.REPAIR]
    assert events[0] == Detection(1.0, observations={"correct(MotionDelta)": False})
    assert events[1].components() == {"MO"}


def test_log_rotates_past_its_size_bound(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    with EventLog(path, max_bytes=200) as log:
        for i in range(20):
            log.append(Detection(float(i), observations={"correct(x)": False}))
    assert path.with_name("events.jsonl.1").exists()
    assert path.stat().st_size <= 400


def test_a_listener_that_raises_is_not_fatal() -> None:
    seen: list[float] = []
    log = EventLog()

    def broken(_: object) -> None:
        raise RuntimeError("view crashed")

    log.subscribe(broken)
    unsubscribe = log.subscribe(lambda e: seen.append(e.at))
    log.append(Detection(1.0))
    unsubscribe()
    log.append(Detection(2.0))
    assert seen == [1.0]


@pytest.mark.parametrize(
    "line, message",
    [
        ("{", "not a JSON event"),
        ("[]", "must be a JSON object"),
        ('{"kind": "nope", "at": 1}', "unknown event kind"),
        ('{"kind": "detection"}', "needs a number 'at'"),
    ],
)
def test_a_bad_event_line_names_file_and_line(tmp_path: Path, line: str, message: str) -> None:
    path = tmp_path / "events.jsonl"
    path.write_text('{"kind": "recovered", "at": 1.0}\n' + line + "\n", encoding="utf-8")
    with pytest.raises(ObservationError) as caught:
        read_events(path)
    assert f"{path}:2:" in str(caught.value) and message in str(caught.value)
