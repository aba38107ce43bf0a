"""The supervision runtime: the supervisor's events, its state machine and its loop
(seed Sections 6.3-6.5 and 7.4).

``from mbd.supervision import Supervisor, run_supervisor``: the pure state machine
(:class:`~mbd.supervision.supervisor.Supervisor`, one :class:`Phase`), the loop that
drives it (:class:`~mbd.supervision.loop.SupervisorLoop`, :func:`run_supervisor`),
the :class:`~mbd.supervision.source.ObservationSource` protocol, the adaptive
:class:`~mbd.supervision.window.StableWindow` and the one health verdict
(:func:`~mbd.supervision.health.assess`).  docs/supervisor.md has an example.
"""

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
from mbd.supervision.health import Health, assess
from mbd.supervision.loop import SupervisorLoop, run_supervisor
from mbd.supervision.source import ObservationSource
from mbd.supervision.supervisor import Phase, Supervisor
from mbd.supervision.window import StableWindow

__all__ = [
    "Health", "ObservationSource", "Phase", "StableWindow", "Supervisor", "SupervisorLoop", "assess",
    "run_supervisor",
    "EVENT_TYPES", "Action", "Detection", "Diagnosis", "Escalation", "Event", "EventKind",
    "EventLog", "Finding", "NoDiagnosis", "Observation", "Plan", "Recovered", "Repair",
    "RepairStarted", "Started", "Stopped", "event_from_json", "event_to_json", "read_events",
]
