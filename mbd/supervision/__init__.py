"""The supervision runtime: the supervisor's events, its state machine and its loop
(seed Sections 6.3-6.5 and 7.4).

``from mbd.supervision import Supervisor, run_supervisor``: the pure state machine
(:class:`~mbd.supervision.supervisor.Supervisor`, one :class:`Phase`), the loop that
drives it (:class:`~mbd.supervision.loop.SupervisorLoop`, :func:`run_supervisor`),
the :class:`~mbd.supervision.source.ObservationSource` protocol, the adaptive
:class:`~mbd.supervision.window.StableWindow`; the one health verdict is
:func:`mbd.health.assess`.  docs/supervisor.md has an example.
"""

from typing import TYPE_CHECKING

from mbd.lazy import lazy_exports

if TYPE_CHECKING:
    from mbd.events import (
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
    from mbd.supervision.loop import SupervisorLoop, run_supervisor
    from mbd.supervision.source import ObservationSource
    from mbd.supervision.supervisor import Phase, Supervisor
    from mbd.supervision.window import StableWindow

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "EVENT_TYPES": "mbd.events",
        "Action": "mbd.events",
        "Detection": "mbd.events",
        "Diagnosis": "mbd.events",
        "Escalation": "mbd.events",
        "Event": "mbd.events",
        "EventKind": "mbd.events",
        "EventLog": "mbd.events",
        "Finding": "mbd.events",
        "NoDiagnosis": "mbd.events",
        "Observation": "mbd.events",
        "Plan": "mbd.events",
        "Recovered": "mbd.events",
        "Repair": "mbd.events",
        "RepairStarted": "mbd.events",
        "Started": "mbd.events",
        "Stopped": "mbd.events",
        "event_from_json": "mbd.events",
        "event_to_json": "mbd.events",
        "read_events": "mbd.events",
        "SupervisorLoop": "mbd.supervision.loop",
        "run_supervisor": "mbd.supervision.loop",
        "ObservationSource": "mbd.supervision.source",
        "Phase": "mbd.supervision.supervisor",
        "Supervisor": "mbd.supervision.supervisor",
        "StableWindow": "mbd.supervision.window",
    },
)

__all__ = [
    "ObservationSource",
    "Phase",
    "StableWindow",
    "Supervisor",
    "SupervisorLoop",
    "run_supervisor",
    "EVENT_TYPES",
    "Action",
    "Detection",
    "Diagnosis",
    "Escalation",
    "Event",
    "EventKind",
    "EventLog",
    "Finding",
    "NoDiagnosis",
    "Observation",
    "Plan",
    "Recovered",
    "Repair",
    "RepairStarted",
    "Started",
    "Stopped",
    "event_from_json",
    "event_to_json",
    "read_events",
]
