"""The supervision runtime: the supervisor's events, its state machine and its loop
(seed Sections 6.3-6.5 and 7.4)."""

from mbd.supervision.events import (
    EVENT_TYPES,
    Action,
    Detection,
    Diagnosis,
    Escalation,
    Event,
    EventKind,
    EventLog,
    Finding,
    NoDiagnosis,
    Observation,
    Plan,
    Recovered,
    Repair,
    RepairStarted,
    Started,
    Stopped,
    event_from_json,
    event_to_json,
    read_events,
)

__all__ = [
    "EVENT_TYPES", "Action", "Detection", "Diagnosis", "Escalation", "Event", "EventKind",
    "EventLog", "Finding", "NoDiagnosis", "Observation", "Plan", "Recovered", "Repair",
    "RepairStarted", "Started", "Stopped", "event_from_json", "event_to_json", "read_events",
]
