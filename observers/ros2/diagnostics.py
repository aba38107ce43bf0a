"""The supervisor's verdict on ``/diagnostics``, as ROS 2 tools read it.

:class:`DiagnosticsReporter` listens to the supervisor's events (like the live view) and
publishes a ``diagnostic_msgs/msg/DiagnosticArray`` on ``/diagnostics`` of the robot's
domain, as a ROS 2 node (``/mbd_supervisor`` by default) with its node and publisher
liveliness tokens and the rmw_zenoh attachment (:class:`mbd.observers.ros2.participant.Participant`),
so rqt_robot_monitor, the diagnostic aggregator and Foxglove show one status per component:

* ``OK`` while its observations are known and none of them says a fault;
* ``ERROR`` while it is in a diagnosis (or a finding), with the diagnosis as message;
* ``WARN`` while the supervisor restarts it;
* ``STALE`` while one of its observations is unknown (and before the first verdict).

A status is named ``mbd/<component>``; its ``hardware_id`` is the component's ROS node
(``ros-node``) or, without one, the component's name.  The array goes out on every change
and once a second.
"""

from __future__ import annotations

import re
import threading
import time
from typing import Any, Callable

__all__ = ["DiagnosticsReporter", "OK", "WARN", "ERROR", "STALE", "STATUS_PREFIX", "DIAGNOSTICS_TYPE"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}
STATUS_PREFIX = "mbd/"
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
_ARGUMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*\(([^()]*)\)$")


class _State:
    __slots__ = ("level", "message", "unknown", "false")

    def __init__(self) -> None:
        self.level = STALE
        self.message = "no verdict yet"
        self.unknown: set[str] = set()
        self.false: set[str] = set()


class DiagnosticsReporter:
    """Publish the supervisor's verdict per component on ``/diagnostics``."""

    def __init__(
        self,
        model: Any,
        session: Any,
        domain: int = 0,
        node: str = "/mbd_supervisor",
        period: float = 1.0,
        clock: Callable[[], int] = time.time_ns,
    ) -> None:
        from mbd.observers.ros2.participant import Participant

        self.model = model
        self.period = period
        self.clock = clock
        self.participant = Participant(session, node, domain=domain)
        self.publisher = self.participant.publisher("/diagnostics", DIAGNOSTICS_TYPE)
        self.states: dict[str, _State] = {name: _State() for name in model.components}
        self._owners = self._atom_owners(model)
        self._lock = threading.Lock()
        self._changed = threading.Event()
        self._stop = threading.Event()
        self._restarting: set[str] = set()
        self.published = 0
        self._thread = threading.Thread(target=self._run, name="mbd-ros2-diagnostics", daemon=True)
        self._thread.start()

    @staticmethod
    def _atom_owners(model: Any) -> dict[str, tuple[str, ...]]:
        """Connection or component name -> the components an atom about it concerns."""
        owners: dict[str, list[str]] = {name: [name] for name in model.components}
        for name, component in model.components.items():
            for output in getattr(component, "outputs", ()):
                owners.setdefault(output.connection, []).append(name)
        return {k: tuple(v) for k, v in owners.items()}

    def _components_of(self, atom: str) -> tuple[str, ...]:
        match = _ARGUMENT.match(atom)
        if not match:
            return ()
        return self._owners.get(match.group(1).strip(), ())

    # -- events -----------------------------------------------------------------

    def __call__(self, event: Any) -> None:
        """Take one supervisor event (the :class:`mbd.events.EventLog` listener)."""
        kind = event.KIND.value
        with self._lock:
            if kind == "observation":
                for name in self._components_of(event.atom):
                    state = self.states[name]
                    state.unknown.discard(event.atom)
                    state.false.discard(event.atom)
                    if event.value is None:
                        state.unknown.add(event.atom)
                    elif event.value is False:
                        state.false.add(event.atom)
                    self._settle(name)
            elif kind in ("diagnosis", "finding"):
                shown = " or ".join("{" + ", ".join(d) + "}" for d in event.diagnoses)
                for name in {c for d in event.diagnoses for c in d if c in self.states}:
                    state = self.states[name]
                    state.level, state.message = ERROR, f"diagnosed: {shown}"
            elif kind == "repair-started":
                self._restarting = set(event.stop_order) | set(event.start_order)
                for name in self._restarting & set(self.states):
                    state = self.states[name]
                    state.level, state.message = WARN, f"restarting (repair {event.attempt})".replace(" ()", "")
            elif kind == "repair":
                self._restarting = set()
                for name in set(event.failed) & set(self.states):
                    state = self.states[name]
                    state.level, state.message = ERROR, f"repair {event.outcome}: {event.detail}".rstrip(": ")
                for name in (set(event.stopped) | set(event.started)) - set(event.failed):
                    if name in self.states:
                        self.states[name].message = f"restarted (repair {event.outcome})"
            elif kind == "recovered":
                for name in self.states:
                    self._settle(name, recovered=True)
            else:
                return
        self._changed.set()

    def _settle(self, name: str, recovered: bool = False) -> None:
        """The level the observations alone give (a diagnosis or a restart holds until it ends)."""
        state = self.states[name]
        if name in self._restarting:
            return
        if state.level == ERROR and not recovered:
            return
        if state.unknown:
            state.level, state.message = STALE, "unknown: " + ", ".join(sorted(state.unknown))
        elif state.false and not recovered:
            state.level, state.message = ERROR, "false: " + ", ".join(sorted(state.false))
        else:
            state.level, state.message = OK, "healthy"

    # -- publishing -------------------------------------------------------------

    def array(self) -> Any:
        """The DiagnosticArray of the current verdict."""
        from mbd.observers.ros2.wire import message

        now = self.clock()
        stamp = message("builtin_interfaces/msg/Time", sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)
        statuses = []
        with self._lock:
            for name in sorted(self.states):
                state = self.states[name]
                node = self.model.components[name].attributes.get("ros-node", "")
                values = [
                    message("diagnostic_msgs/msg/KeyValue", key="component", value=name),
                    message("diagnostic_msgs/msg/KeyValue", key="level", value=LEVEL_NAMES[state.level]),
                ]
                if node:
                    values.append(message("diagnostic_msgs/msg/KeyValue", key="ros_node", value=node))
                statuses.append(
                    message(
                        "diagnostic_msgs/msg/DiagnosticStatus",
                        level=state.level,
                        name=f"{STATUS_PREFIX}{name}",
                        message=state.message,
                        hardware_id=node or name,
                        values=values,
                    )
                )
        header = message("std_msgs/msg/Header", stamp=stamp, frame_id="")
        return message(DIAGNOSTICS_TYPE, header=header, status=statuses)

    def publish(self) -> None:
        self.publisher.publish(self.array())
        self.published += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            self._changed.clear()
            try:
                self.publish()
            except Exception:  # a closed session at shutdown: nothing more to publish
                if self._stop.is_set():
                    return
            self._changed.wait(self.period)

    def close(self) -> None:
        self._stop.set()
        self._changed.set()
        self._thread.join(5.0)
        self.participant.close()
