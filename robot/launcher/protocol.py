"""The launcher's Zenoh protocol (it lives in :mod:`mbd.repair.launcher_protocol`, so that
``mbd supervise`` speaks it without importing ``robot``; see docs/repair.md)."""

from mbd.repair.launcher_protocol import OPERATIONS, PREFIX, status_from_json, status_to_json

__all__ = ["PREFIX", "OPERATIONS", "status_to_json", "status_from_json"]
