"""Repair: restart planning (the seed's Section 6.4), hardware actions and findings (Section 7.2-7.4),
policy, history and process control, local or over Zenoh.

The public names are re-exported here; each lives in the module named after it.
"""

from typing import TYPE_CHECKING

from mbd.lazy import lazy_exports

if TYPE_CHECKING:
    from mbd.repair.budget import RestartWindow
    from mbd.repair.executor import RepairExecutor, RepairReport, RepairStep, StepKind
    from mbd.repair.history import HistoryEntry, RepairHistory
    from mbd.repair.launch import LaunchSpec, Readiness, parse_launch_specs
    from mbd.repair.local_process import LocalProcessControl
    from mbd.repair.outcome import Outcome
    from mbd.repair.planner import RepairAction, RepairPlan, RestartSet, default_managed, plan_repair
    from mbd.repair.policy import (
        DEFAULT_BUDGET,
        DEFAULT_POLICY,
        ActionSpec,
        Budget,
        RepairPolicy,
        SafeAction,
        parse_policy,
    )
    from mbd.repair.process_control import ActionControl, ComponentStatus, ProcessControl, ProcessState

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "RestartWindow": "mbd.repair.budget",
        "RepairExecutor": "mbd.repair.executor",
        "RepairReport": "mbd.repair.executor",
        "RepairStep": "mbd.repair.executor",
        "StepKind": "mbd.repair.executor",
        "Outcome": "mbd.repair.outcome",
        "HistoryEntry": "mbd.repair.history",
        "RepairHistory": "mbd.repair.history",
        "LaunchSpec": "mbd.repair.launch",
        "Readiness": "mbd.repair.launch",
        "parse_launch_specs": "mbd.repair.launch",
        "LocalProcessControl": "mbd.repair.local_process",
        "RepairAction": "mbd.repair.planner",
        "RepairPlan": "mbd.repair.planner",
        "RestartSet": "mbd.repair.planner",
        "default_managed": "mbd.repair.planner",
        "plan_repair": "mbd.repair.planner",
        "DEFAULT_BUDGET": "mbd.repair.policy",
        "DEFAULT_POLICY": "mbd.repair.policy",
        "ActionSpec": "mbd.repair.policy",
        "Budget": "mbd.repair.policy",
        "RepairPolicy": "mbd.repair.policy",
        "SafeAction": "mbd.repair.policy",
        "parse_policy": "mbd.repair.policy",
        "ActionControl": "mbd.repair.process_control",
        "ComponentStatus": "mbd.repair.process_control",
        "ProcessState": "mbd.repair.process_control",
        "ProcessControl": "mbd.repair.process_control",
    },
)

__all__ = [
    "DEFAULT_BUDGET",
    "DEFAULT_POLICY",
    "ActionControl",
    "ActionSpec",
    "Budget",
    "ComponentStatus",
    "HistoryEntry",
    "LaunchSpec",
    "LocalProcessControl",
    "ProcessControl",
    "Readiness",
    "RepairAction",
    "StepKind",
    "Outcome",
    "ProcessState",
    "RepairExecutor",
    "RepairHistory",
    "RepairPlan",
    "RepairPolicy",
    "RepairReport",
    "RepairStep",
    "RestartSet",
    "RestartWindow",
    "SafeAction",
    "default_managed",
    "parse_launch_specs",
    "parse_policy",
    "plan_repair",
]
