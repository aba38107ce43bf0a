"""Repair: restart planning (the seed's Section 6.4), hardware actions and findings (Section 7.2-7.4),
policy, history and process control, local or over Zenoh.

The public names are re-exported here; each lives in the module named after it.
"""

from mbd.repair.budget import RestartWindow
from mbd.repair.executor import RepairEvent, RepairExecutor, RepairReport, RepairStep
from mbd.repair.history import HistoryEntry, RepairHistory
from mbd.repair.launch import LaunchSpec, Readiness, parse_launch_specs
from mbd.repair.local_process import LocalProcessControl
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
from mbd.repair.process_control import ActionControl, ComponentStatus, ProcessControl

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
    "RepairEvent",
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
