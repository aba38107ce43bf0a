"""Repair: restart planning (the seed's Section 6.4), policy, history and process control.

The public names are re-exported here; each lives in the module named after it.
"""

from mbd.repair.budget import RestartWindow
from mbd.repair.executor import RepairEvent, RepairExecutor, RepairReport
from mbd.repair.history import HistoryEntry, RepairHistory
from mbd.repair.launch import LaunchSpec, Readiness, parse_launch_specs
from mbd.repair.local_process import LocalProcessControl
from mbd.repair.planner import RepairPlan, RestartSet, plan_repair
from mbd.repair.policy import Budget, RepairPolicy, SafeAction, parse_policy
from mbd.repair.process_control import ComponentStatus, ProcessControl

__all__ = [
    "Budget",
    "ComponentStatus",
    "HistoryEntry",
    "LaunchSpec",
    "LocalProcessControl",
    "ProcessControl",
    "Readiness",
    "RepairEvent",
    "RepairExecutor",
    "RepairHistory",
    "RepairPlan",
    "RepairPolicy",
    "RepairReport",
    "RestartSet",
    "RestartWindow",
    "SafeAction",
    "parse_launch_specs",
    "parse_policy",
    "plan_repair",
]

