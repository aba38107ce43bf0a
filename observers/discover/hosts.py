"""Which process on this host is a discovered component, when that is unambiguous.

The rules, on each live process's arguments (psutil; zombies and this process left out):

- a ROS 2 node ``/ns/name`` is the process with the argument ``__node:=name`` (the
  remapping ``ros2 run`` and launch files write) and, outside the root namespace,
  ``__ns:=/ns``; without a remapping, a program named ``name`` (a node binary in the
  root namespace, as ``ros2 run pkg name`` runs it) or an option whose value is the
  node's full name (``--name /ns/name``);
- a plain Zenoh component is the process one of whose arguments is its liveliness
  token's key, or its name (``--name sensor``, ``--name=sensor``), or a program or
  script file named after it (``sensor``, ``./sensor.py``, ``/opt/bin/sensor``).

A component is identified only when exactly one process fits, or when of several that
fit exactly one names the watched endpoint's address (``127.0.0.1:7447``) in its
arguments (two copies of one program on two systems of this host); otherwise they are
reported as ambiguous and get no ``processes`` observer.  An identified process gives the
observer's pattern (:func:`mbd.repair.launch.command_pattern` of its whole command
line, the pattern a ``<launch>`` of that command would give) and a ``<launch>``
suggestion with its command line and working folder.
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Sequence

from mbd.observers.discover.system import Participant
from mbd.repair.launch import command_pattern

__all__ = ["HostProcess", "Identified", "host_processes", "identify"]


@dataclass(frozen=True)
class HostProcess:
    """One live process: its pid, arguments and working folder (None when unreadable)."""

    pid: int
    argv: tuple[str, ...]
    cwd: str | None = None


@dataclass(frozen=True)
class Identified:
    """What was found of one component on this host: the process (None when none or
    several fit) and how many fit."""

    process: HostProcess | None
    matches: int

    @property
    def pattern(self) -> str | None:
        return command_pattern(self.process.argv) if self.process is not None else None

    @property
    def command(self) -> str | None:
        return shlex.join(self.process.argv) if self.process is not None else None


def host_processes() -> list[HostProcess]:
    """The live processes of this host with a command line (kernel threads, zombies and
    this process left out)."""
    import psutil

    me = os.getpid()
    found = []
    for proc in psutil.process_iter(["pid", "cmdline", "status"]):
        try:
            info = proc.info
            if info["pid"] == me or info["status"] == psutil.STATUS_ZOMBIE or not info["cmdline"]:
                continue
            try:
                cwd: str | None = proc.cwd()
            except (psutil.AccessDenied, psutil.ZombieProcess):
                cwd = None
            found.append(HostProcess(info["pid"], tuple(info["cmdline"]), cwd))
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return found


def _ros_fits(node: str, argv: Sequence[str]) -> bool:
    namespace, _, name = node.rpartition("/")
    if f"__node:={name}" in argv:
        if namespace in ("", "/"):
            return not any(a.startswith("__ns:=") and a not in ("__ns:=/", "__ns:=") for a in argv)
        return f"__ns:={namespace}" in argv
    if any(a.startswith("__node:=") for a in argv):
        return False  # remapped to another name
    if namespace in ("", "/") and argv and PurePosixPath(argv[0]).name == name:
        return True  # a node binary run without remapping (ros2 run pkg talker)
    for i, arg in enumerate(argv[1:], start=1):
        if arg == node and argv[i - 1].startswith("-"):
            return True  # --name /ns/talker
        if arg.startswith("-") and "=" in arg and arg.split("=", 1)[1] == node:
            return True
    return False


def _plain_fits(name: str, token: str | None, argv: Sequence[str]) -> bool:
    if not argv:
        return False
    program = PurePosixPath(argv[0]).name
    if program == name:
        return True
    for i, arg in enumerate(argv[1:], start=1):
        if arg == name and i > 0 and argv[i - 1].startswith("-"):
            return True
        if token is not None and arg == token:
            return True
        if arg.startswith("-") and "=" in arg and arg.split("=", 1)[1] == name:
            return True
        if not arg.startswith("-") and ("/" in arg or "." in arg):
            path = PurePosixPath(arg)
            if path.stem == name and path.suffix in ("", ".py", ".sh", ".js", ".rb", ".pl"):
                return True
    return False


def identify(
    participant: Participant, name: str, processes: Sequence[HostProcess], endpoint: str | None = None
) -> Identified:
    """The process of ``participant`` (model name ``name``) among ``processes``; of
    several that fit, the one that names ``endpoint``'s address."""
    if participant.ros_node is not None:
        node = participant.ros_node
        fits = [p for p in processes if _ros_fits(node, p.argv)]
    else:
        fits = [p for p in processes if _plain_fits(name, participant.token, p.argv)]
    if len(fits) > 1 and endpoint is not None:
        address = endpoint.split("/", 1)[-1].split("#", 1)[0]
        naming = [p for p in fits if any(address in arg for arg in p.argv)]
        if len(naming) == 1:
            return Identified(naming[0], 1)
    return Identified(fits[0] if len(fits) == 1 else None, len(fits))
