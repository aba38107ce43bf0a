"""Launch descriptions: how to run a component's processes, and how to tell they are up.

A model file may say how each component is run, next to its SAM::

    <launch component="MO" command="python -m mbd.robot.services.motion" processes="1"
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

import os
import re
import shlex
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

from mbd.errors import RepairError
from mbd.models.attributes import Attributes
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
    def alive(cls, seconds: float) -> Readiness:
        return cls("alive", seconds=seconds)

    @classmethod
    def by_command(cls, command: Sequence[str] | str, interval: float = 0.1) -> Readiness:
        words = tuple(shlex.split(command)) if isinstance(command, str) else tuple(command)
        return cls("command", seconds=0.0, command=resolve_command(words), interval=interval)

    @classmethod
    def by_probe(cls, probe: Callable[[], bool], interval: float = 0.05) -> Readiness:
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
    (``(^| )-m mbd\\.robot\\.services\\.mo( |$)`` for ``python -m mbd.robot.services.mo``), so
    any interpreter or path to the program matches; a command of one word is
    found by the program's file name.
    """
    words = tuple(argv)
    if len(words) > 1:
        return rf"(^| ){re.escape(' '.join(words[1:]))}( |$)"
    return rf"(^|/){re.escape(os.path.basename(words[0]))}( |$)"


def _error(message: str, location: Location | None, model: Model) -> RepairError:
    return RepairError.at(message, location, model.source)


def _seconds(text: str, what: str, location: Location | None, model: Model, allow_zero: bool = False) -> float:
    return Attributes("ready", {what: text}, location, source=model.source, error=RepairError).seconds(
        what, allow_zero=allow_zero
    )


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
    attributes = Attributes("launch", decl.attributes, loc, source=model.source, error=RepairError)
    attributes.check_known(_LAUNCH_ATTRIBUTES)
    component = attributes.required("component")
    if model.components and component not in model.components:
        raise attributes.error(f"<launch> names component {component!r}, which the model does not declare")
    try:
        words = shlex.split(attributes.optional("command") or "")
    except ValueError as error:
        raise attributes.error(f"<launch> command of {component} does not parse: {error}") from None
    env = _arguments_and_environment(decl, words, model)
    if not words:
        raise attributes.error(f"<launch> of {component} needs a command")
    declared = model.components.get(component)
    return LaunchSpec(
        component=component,
        argv=resolve_command(words),
        env=env,
        cwd=_folder(attributes.optional("cwd"), model),
        processes=attributes.integer("processes", (declared.processes if declared else None) or 1, minimum=1),
        stop_timeout=attributes.seconds("stop-timeout-s", 2.0, allow_zero=True),
        ready=parse_readiness(attributes.text("ready", "alive:0.2"), loc, model),
        ready_timeout=attributes.seconds("ready-timeout-s", 10.0),
        inherit_env=attributes.boolean("inherit-env", True),
        location=loc,
    )


def _arguments_and_environment(decl: Declaration, words: list[str], model: Model) -> dict[str, str]:
    """Append the ``<arg>`` children to ``words``; the ``<env>`` children as a mapping."""
    env: dict[str, str] = {}
    for child in decl.children:
        cloc = child.location or decl.location
        if child.tag == "arg":
            words.append(child.attributes.get("value", child.text))
        elif child.tag == "env":
            name = child.attributes.get("name", "")
            if not name or "=" in name:
                raise _error("<env> needs a name without '='", cloc, model)
            env[name] = child.attributes.get("value", child.text)
        else:
            raise _error(f"<launch> may hold <arg> and <env>, not <{child.tag}>", cloc, model)
    return env


def _folder(cwd: str | None, model: Model) -> str | None:
    """``cwd`` relative to the model file's folder."""
    if cwd is None or os.path.isabs(cwd) or not model.source:
        return cwd
    return str(Path(model.source).resolve().parent / cwd)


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
