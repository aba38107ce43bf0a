"""``mbd discover``: a model file from a running system.

The command watches a live Zenoh system (plain Zenoh, or ROS 2 over rmw_zenoh) for a
while and writes a model that ``mbd validate`` accepts and ``mbd supervise`` runs:
components from liveliness tokens and key prefixes (or ROS 2 nodes), connections from
the keys (or topics) with the rate measured on them, ``periodic`` and ``liveliness``
observers, ``processes`` observers where a component's process is identified on this
host, and dependencies guessed from the data flow (to be reviewed).  docs/discover.md
describes the rules.

Modules: :mod:`.rates` (the period rule), :mod:`.system` (what was seen),
:mod:`.plain` (plain Zenoh: tokens and keys to components), :mod:`.hosts` (processes on
this host), :mod:`.infer` (what was seen to a discovered model), :mod:`.writer` (the
XML), :mod:`.watch` (the Zenoh session), :mod:`.cli` (the command).
"""

from __future__ import annotations

__all__: list[str] = []
