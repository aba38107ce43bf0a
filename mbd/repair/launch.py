"""Launch descriptions: how to run a component's processes, and how to tell they are up.

A model file may say how each component is run, next to its SAM::

    <launch component="MO" command="python -m robot.services.motion" processes="1"
            stop-timeout-s="2" ready="alive:0.5" ready-timeout-s="10" cwd=".">
      <arg>--port</arg> <arg>7447</arg>
      <env name="MBD_LOG" value="info"/>
    </launch>

``command`` is split like a shell would (no shell runs it); a first word
``python`` means the interpreter running mbd (``sys.executable``), so a
virtual environment is used as is.  ``<arg>`` children append arguments.
``<env>`` children add to the environment (``inherit-env="false"`` starts from
an empty one).  ``cwd`` is relative to the model file's folder.
``processes`` is the number of live processes of the component's process group
once it is up (the expected count of the process observer).  ``ready`` is
``alive:SECONDS`` (up when its processes have lived that long) or
``command:CMD`` (up when ``CMD`` exits with 0, probed every 0.1 s); the default
is ``alive:0.2``.

:class:`LaunchSpec` is also built directly from Python, where ``ready`` may be
a :class:`Readiness` with any callable ``probe``.
"""

from __future__ import annotations

import math
import os
import re
import shlex
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from mbd.errors import RepairError
from mbd.models.model import Declaration, Location, Model

__all__ = ["Readiness", "LaunchSpec", "parse_launch_specs", "parse_readiness", "resolve_command", "command_pattern"]


@dataclass(frozen=True)
class Readiness:
    """When a started component counts as up.

    ``kind`` is ``"alive"`` (its processes lived ``seconds``), ``"command"``
    (``command`` exits with 0) or ``"probe"`` (``probe()`` returns True).  The
    expected number of processes must be live in every case.
    """

    kind: str = "alive"
    seconds: float = 0.2
    command: tuple[str, ...] = ()
    probe: Callable[[], bool] | None = None
    interval: float = 0.1

    def __post_init__(self) -> None:
        if self.kind not in ("alive", "command", "probe"):
            raise ValueError(f"unknown readiness kind {self.kind!r}")
        if self.kind == "command" and not self.command:
            raise ValueError("readiness 'command' needs a command")
        if self.kind == "probe" and self.probe is None:
            raise ValueError("readiness 'probe' needs a callable")

    @classmethod
    def alive(cls, seconds: float) -> "Readiness":
        return cls("alive", seconds=seconds)

    @classmethod
    def by_command(cls, command: Sequence[str] | str, interval: float = 0.1) -> "Readiness":
        words = tuple(shlex.split(command)) if isinstance(command, str) else tuple(command)
        return cls("command", seconds=0.0, command=resolve_command(words), interval=interval)

    @classmethod
    def by_probe(cls, probe: Callable[[], bool], interval: float = 0.05) -> "Readiness":
        return cls("probe", seconds=0.0, probe=probe, interval=interval)


@dataclass(frozen=True)
class LaunchSpec:
    """How to run one component: the command, its environment, and the rules for up and down.

    ``argv`` is the full command line (program first).  ``env`` is added to
    the supervisor's environment, or replaces it when ``inherit_env`` is
    False.  ``stop_timeout`` is how long a SIGTERM is given before SIGKILL;
    ``ready_timeout`` how long a start may take to become ready.
    """

    component: str
    argv: tuple[str, ...]
    env: Mapping[str, str] = field(default_factory=dict)
    cwd: str | None = None
    processes: int = 1
    stop_timeout: float = 2.0
    ready: Readiness = field(default_factory=Readiness)
    ready_timeout: float = 10.0
    inherit_env: bool = True
    location: Location | None = None

    def __post_init__(self) -> None:
        if not self.argv:
            raise ValueError(f"launch of {self.component}: empty command")
        if self.processes < 1:
            raise ValueError(f"launch of {self.component}: processes must be at least 1")
        if not (self.stop_timeout >= 0 and self.ready_timeout > 0):
            raise ValueError(f"launch of {self.component}: timeouts must be positive")

    def environment(self) -> dict[str, str]:
        """The environment the process starts with."""
        base = dict(os.environ) if self.inherit_env else {}
        base.update(self.env)
        return base


def resolve_command(words: Sequence[str]) -> tuple[str, ...]:
    """Replace a leading ``python`` by the running interpreter."""
    words = tuple(words)
    if words and words[0] in ("python", "python3"):
        return (sys.executable,) + words[1:]
    return words


def command_pattern(argv: Sequence[str]) -> str:
    """A regular expression finding the processes of ``argv`` by their command line.

    It searches the words after the program, as written and between spaces
    (``(^| )-m robot\\.services\\.mo( |$)`` for ``python -m robot.services.mo``), so
    any interpreter or path to the program matches; a command of one word is
    found by the program's file name.
    """
    words = tuple(argv)
    if len(words) > 1:
        return rf"(^| ){re.escape(' '.join(words[1:]))}( |$)"
    return rf"(^|/){re.escape(os.path.basename(words[0]))}( |$)"


def _error(message: str, location: Location | None, model: Model) -> RepairError:
    if location is not None:
        return RepairError(message, location.source, location.line)
    return RepairError(message, model.source)


def _seconds(text: str, what: str, location: Location | None, model: Model, allow_zero: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _error(f"{what} must be a number of seconds, not {text!r}", location, model) from None
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise _error(f"{what} must be a positive number of seconds, not {text!r}", location, model)
    return value


def parse_readiness(text: str, location: Location | None, model: Model) -> Readiness:
    """Parse ``alive:SECONDS`` or ``command:CMD``."""
    kind, _, rest = text.partition(":")
    kind = kind.strip()
    if kind == "alive":
        return Readiness.alive(_seconds(rest.strip() or "0.2", "ready alive time", location, model, True))
    if kind == "command":
        try:
            words = shlex.split(rest)
        except ValueError as error:
            raise _error(f"ready command does not parse: {error}", location, model) from None
        if not words:
            raise _error("ready 'command:' needs a command after the colon", location, model)
        return Readiness.by_command(words)
    raise _error(f"ready must be 'alive:SECONDS' or 'command:CMD', not {text!r}", location, model)


_LAUNCH_ATTRIBUTES = frozenset(
    {"component", "command", "processes", "stop-timeout-s", "ready", "ready-timeout-s", "cwd", "inherit-env"}
)


def _parse_one(decl: Declaration, model: Model) -> LaunchSpec:
    loc = decl.location
    attrs = dict(decl.attributes)
    unknown = sorted(set(attrs) - _LAUNCH_ATTRIBUTES)
    if unknown:
        raise _error(
            f"<launch> has unknown attribute {unknown[0]!r} (known: {', '.join(sorted(_LAUNCH_ATTRIBUTES))})",
            loc,
            model,
        )
    component = attrs.get("component", "")
    if not component:
        raise _error("<launch> needs a component attribute", loc, model)
    if model.components and component not in model.components:
        raise _error(f"<launch> names component {component!r}, which the model does not declare", loc, model)
    command = attrs.get("command", "")
    try:
        words = shlex.split(command)
    except ValueError as error:
        raise _error(f"<launch> command of {component} does not parse: {error}", loc, model) from None
    env: dict[str, str] = {}
    for child in decl.children:
        cloc = child.location or loc
        if child.tag == "arg":
            words.append(child.attributes.get("value", child.text))
        elif child.tag == "env":
            name = child.attributes.get("name", "")
            if not name or "=" in name:
                raise _error("<env> needs a name without '='", cloc, model)
            env[name] = child.attributes.get("value", child.text)
        else:
            raise _error(f"<launch> may hold <arg> and <env>, not <{child.tag}>", cloc, model)
    if not words:
        raise _error(f"<launch> of {component} needs a command", loc, model)
    processes_text = attrs.get("processes")
    if processes_text is None:
        declared = model.components.get(component)
        processes = declared.processes if declared is not None and declared.processes else 1
    else:
        try:
            processes = int(processes_text)
        except ValueError:
            processes = 0
        if processes < 1:
            raise _error(f"processes must be a whole number of at least 1, not {processes_text!r}", loc, model)
    stop_timeout = _seconds(attrs.get("stop-timeout-s", "2"), "stop-timeout-s", loc, model, allow_zero=True)
    ready_timeout = _seconds(attrs.get("ready-timeout-s", "10"), "ready-timeout-s", loc, model)
    ready = parse_readiness(attrs.get("ready", "alive:0.2"), loc, model)
    cwd = attrs.get("cwd")
    if cwd is not None and not os.path.isabs(cwd):
        cwd = str(Path(model.source).resolve().parent / cwd) if model.source else cwd
    inherit = attrs.get("inherit-env", "true")
    if inherit not in ("true", "false"):
        raise _error(f"inherit-env must be true or false, not {inherit!r}", loc, model)
    return LaunchSpec(
        component=component,
        argv=resolve_command(words),
        env=env,
        cwd=cwd,
        processes=processes,
        stop_timeout=stop_timeout,
        ready=ready,
        ready_timeout=ready_timeout,
        inherit_env=inherit == "true",
        location=loc,
    )


def parse_launch_specs(model: Model) -> list[LaunchSpec]:
    """Every ``<launch>`` element of the model, in file order; one per component."""
    specs: list[LaunchSpec] = []
    seen: dict[str, LaunchSpec] = {}
    for decl in model.declarations_named("launch"):
        spec = _parse_one(decl, model)
        if spec.component in seen:
            first = seen[spec.component].location
            where = f" (first at line {first.line})" if first is not None and first.line else ""
            raise _error(f"component {spec.component} has a second <launch>{where}", decl.location, model)
        seen[spec.component] = spec
        specs.append(spec)
    return specs
