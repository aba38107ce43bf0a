"""The discovered model as an XML model file (docs/contracts.md section 1), with the
comments a user needs to review it; written atomically.

Every element is one the model reader and the observer registry already know, so the
file validates and supervises as it stands; what is a guess (dependencies and inputs
from the data flow) or left to the user (``<launch>``) says so in a comment.
"""

from __future__ import annotations

import time
from pathlib import Path
from xml.sax.saxutils import quoteattr

from mbd.observers.discover.infer import Component, Connection, Discovered
from mbd.observers.discover.rates import MARGIN, MIN_SAMPLES
from mbd.repair.history import atomic_write_text

__all__ = ["model_text", "write_model"]


def _comment(text: str, indent: str = "  ") -> str:
    body = text.replace("--", "- -").rstrip("-")
    lines = body.split("\n")
    return "\n".join([f"{indent}<!-- {lines[0]}", *[f"{indent}     {line}" for line in lines[1:]]]) + " -->"


def _attrs(**values: str | None) -> str:
    return " ".join(f"{k.replace('_', '-')}={quoteattr(v)}" for k, v in values.items() if v is not None)


def _rate_note(c: Connection) -> str:
    r = c.rate
    seen = len(c.topic.arrivals)
    if r is None:
        return f"{seen} sample(s) seen: too few (under {MIN_SAMPLES}) to measure a rate, so no observer"
    return (
        f"{r.hz:.3g} Hz measured ({r.samples} samples; gaps median {r.median_gap_ms:.0f} ms,"
        f" 99th percentile {r.p99_gap_ms:.0f} ms)"
    )


def _connection(c: Connection) -> str:
    t = c.topic
    if t.ros_topic is not None:  # the key follows from the topic, its type and the domain in force
        attrs = _attrs(name=c.name, ros_topic=t.ros_topic, ros_type=t.ros_type)
    else:
        attrs = _attrs(name=c.name, kind=t.kind, key=t.key)
    return f"  <connection {attrs}/>  <!-- {_rate_note(c)} -->"


def _component(c: Component) -> list[str]:
    p = c.participant
    # processes="1" wherever presence is observed, so that the SAM's exoneration rule holds
    # correct_processes(x) too (docs/contracts.md, step 4): correct outputs alone (a topic
    # another publisher keeps alive) must not clear a component whose process is gone
    present = c.host.process is not None or c.participant.token is not None
    attrs = _attrs(name=c.name, ros_node=p.ros_node, processes="1" if present else None)
    if not c.outputs:
        return [f"  <component {attrs}/>"]
    lines = [f"  <component {attrs}>"]
    for output, inputs in c.outputs:
        if inputs:
            lines.append(f"    <output {_attrs(connection=output)}>")
            lines += [f"      <input {_attrs(connection=i)}/>" for i in inputs]
            lines.append("    </output>")
        else:
            lines.append(f"    <output {_attrs(connection=output)}/>")
    lines.append("  </component>")
    return lines


def model_text(found: Discovered, *, now: float | None = None) -> str:
    """The model file's text."""
    seen = found.seen
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(time.time() if now is None else now))
    system = f"ROS 2 domain {seen.ros_domain}" if seen.ros_domain is not None else "plain Zenoh"
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        _comment(
            f"Discovered by `mbd discover` on {seen.endpoint} ({system}), {stamp}, watching {seen.duration:g} s.\n"
            f"Periods: {MARGIN:g} x the 99th-percentile gap between samples, rounded up; grace: two periods, at\n"
            "least 1 s.  Review the whole file: what ran during the watch is all it knows.",
            indent="",
        ),
        f"<model {_attrs(name=found.name, format='1')}>",
    ]

    for note in seen.notes:
        out.append(_comment(note))
    out.append("")
    out.append(
        _comment(
            "components: "
            + ("one per ROS 2 node" if seen.ros_domain is not None else "one per liveliness token and key prefix")
        )
    )
    inputs_guessed = any(inputs for c in found.components for _, inputs in c.outputs)
    if inputs_guessed:
        out.append(_comment("guess: each output is computed from every topic its node subscribes (the <input>s)"))
    for component in found.components:
        out += _component(component)

    out.append("")
    for connection in found.connections:
        out.append(_connection(connection))
    for topic, subs in found.unpublished:
        out.append(
            _comment(
                f"{topic}: subscribed by {', '.join(subs)} but published by nobody during the watch:\n"
                "not a connection (an input nobody produces would explain any fault downstream)"
            )
        )

    if found.dependencies or found.cyclic:
        out.append("")
        out.append(
            _comment(
                "dependencies GUESSED from the data flow (a subscriber depends weakly on the publishers\n"
                'of what it subscribes): review them; strength="strong" makes a restart of the\n'
                "publisher restart the subscriber too"
            )
        )
        for d in found.dependencies:
            out.append(f"  <dependency {_attrs(component=d.component, on=d.on, strength=d.strength)}/>")
        for d in found.cyclic:
            out.append(_comment(f"left out, it would close a cycle: {d.component} on {d.on}"))

    out.append("")
    domain = None if found.ros_domain_attribute is None else str(found.ros_domain_attribute)
    for connection in found.connections:
        rate = connection.rate
        if rate is None:
            continue
        timing = {"period_ms": str(rate.period_ms), "grace_ms": str(rate.grace_ms)}
        if connection.topic.ros_topic is not None:
            out.append(
                f"  <observer {_attrs(kind='ros2-topic', connection=connection.name, **timing, domain=domain)}/>"
            )
        else:
            kind = "calls" if connection.topic.kind == "call" else "periodic"
            out.append(f"  <observer {_attrs(kind=kind, connection=connection.name, **timing)}/>")
    for component in found.components:
        token = component.participant.token
        if component.participant.ros_node is not None:  # its node token, in any session
            out.append(f"  <observer {_attrs(kind='ros2-node', component=component.name, domain=domain)}/>")
        elif token is not None:
            out.append(f"  <observer {_attrs(kind='liveliness', component=component.name, token=token)}/>")
        host = component.host
        if host.process is not None:
            out.append(
                f"  <observer {_attrs(kind='processes', component=component.name, pattern=host.pattern, count='1')}/>"
            )
        elif host.matches > 1:
            out.append(_comment(f"{component.name}: {host.matches} processes on this host fit; none observed"))

    out.append("")
    out.append(
        _comment(
            "<launch>: how to start each component is left to you.  With a <launch> per component,\n"
            "`mbd supervise MODEL --launch` starts them and restarts what the diagnosis names.\n"
            "The commands of the processes identified on this host, to start from:"
        )
    )
    suggestions = [c for c in found.components if c.host.process is not None]
    for c in suggestions:
        assert c.host.process is not None
        cwd = c.host.process.cwd
        out.append(_comment(f"<launch {_attrs(component=c.name, command=c.host.command, cwd=cwd)}/>"))
    if not suggestions:
        out.append(_comment("(none identified)"))
    out.append("</model>")
    return "\n".join(out) + "\n"


def write_model(found: Discovered, path: Path) -> None:
    """Write the model to ``path`` atomically."""
    atomic_write_text(path, model_text(found))
