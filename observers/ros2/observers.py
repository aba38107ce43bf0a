"""Observers on the entities of a ROS 2 robot (rmw_zenoh), with the grace, debounce and
unknown handling of every observer (:class:`mbd.observers.observer.Observer`).

* ``ros2-topic``: the topic is published at least every ``period-ms`` (the seed's
  periodic rule, Section 6.3, on the topic's Zenoh key);
* ``ros2-node``: the node's ``NN`` liveliness token is present (``correct_processes``);
* ``ros2-publisher``: some publisher of the topic is declared (its ``MP`` token);
* ``ros2-loss``: at most ``max-loss`` of the messages of the last ``window-ms`` went
  missing, counted from the sequence numbers of the attachments, per publisher;
* ``ros2-latency``: every message of the last ``window-ms`` arrived within
  ``max-latency-ms`` of its source timestamp (the attachment's; clocks of other hosts
  must be synchronised);
* ``ros2-value``: a field of the decoded message (``ranges[0]``, ``linear.x``) against a
  threshold with the hysteresis of the seed's Section 5.2;
* ``ros2-service``: the service answers a request (a Zenoh get with a CDR request)
  within ``timeout-ms``, every ``period-ms`` (``correct(<connection>)``).

Topic and node come from the observer (``topic``, ``type``, ``node``) or from the model
(:mod:`mbd.observers.ros2.model`).
"""

from __future__ import annotations

import re
import time
from collections import deque
from typing import TYPE_CHECKING, Any, ClassVar, Mapping

from mbd.errors import ModelError
from mbd.models.model import Declaration, Model
from mbd.observers.liveliness import LivelinessObserver
from mbd.observers.observer import Clock, Observer, after
from mbd.observers.periodic import PeriodicObserver
from mbd.observers.probe import Outcome, ProbeObserver
from mbd.observers.ros2.model import (
    entity_token_selector,
    node_token_selector,
    ros_domain,
    ros_node,
    ros_topic,
)
from mbd.observers.ros2.names import PUBLISHER
from mbd.observers.value import ValueObserver

if TYPE_CHECKING:
    import zenoh

__all__ = [
    "TopicObserver",
    "NodeObserver",
    "PublisherObserver",
    "LossObserver",
    "LatencyObserver",
    "FieldObserver",
    "ServiceObserver",
    "field_path",
    "field_value",
]

_ROS = frozenset({"topic", "type", "domain"})


class TopicObserver(PeriodicObserver):
    """``<observer kind="ros2-topic" connection="scan" period-ms="300"/>`` (topic and type
    from the connection's ``ros-topic``/``ros-type``, or ``topic``/``type`` here)."""

    kind: ClassVar[str] = "ros2-topic"
    attributes: ClassVar[frozenset[str]] = PeriodicObserver.attributes | _ROS

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        Observer.__init__(self, declaration, model)
        self.json_payload = False  # a ROS 2 message is CDR: every sample counts as a production
        self.period = self.number("period-ms", positive=True) / 1000.0
        self.last_at = None
        self.count = 0
        self.connection = self.connection_name()
        self.topic = ros_topic(self, self.connection)
        self.key = self.topic.key
        self.atoms = self.single_atom(f"correct({self.connection})")


class NodeObserver(LivelinessObserver):
    """``<observer kind="ros2-node" component="laser"/>``: the node's token (``node`` here or
    the component's ``ros-node``) is present; yields ``correct_processes(laser)``."""

    kind: ClassVar[str] = "ros2-node"
    attributes: ClassVar[frozenset[str]] = frozenset({"component", "node", "domain"})

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        Observer.__init__(self, declaration, model)
        component = self.component_name()
        self.node = ros_node(self, component)
        self.token = node_token_selector(ros_domain(self), self.node)
        self.atoms = self.single_atom(f"correct_processes({component})")
        self.alive = set()
        self.answered = False


class PublisherObserver(LivelinessObserver):
    """``<observer kind="ros2-publisher" connection="scan"/>``: some node declares a publisher
    of the topic (its ``MP`` token); yields ``correct(scan)``."""

    kind: ClassVar[str] = "ros2-publisher"
    attributes: ClassVar[frozenset[str]] = frozenset({"connection"}) | _ROS

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        Observer.__init__(self, declaration, model)
        connection = self.connection_name()
        self.topic = ros_topic(self, connection)
        self.token = entity_token_selector(self.topic.domain, PUBLISHER, self.topic.name, self.topic.type)
        self.atoms = self.single_atom(f"correct({connection})")
        self.alive = set()
        self.answered = False


class _AttachmentObserver(Observer):
    """Samples of a topic with their attachments, kept for the last ``window-ms``."""

    attributes: ClassVar[frozenset[str]] = frozenset({"connection", "window-ms"}) | _ROS

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.connection = self.connection_name()
        self.topic = ros_topic(self, self.connection)
        self.atoms = self.single_atom(f"correct({self.connection})")
        self.window = self.number("window-ms", 1000.0, positive=True) / 1000.0
        #: (arrival, ...) per sample of the window, oldest first.
        self.recent: deque[tuple[float, float]] = deque()
        self.malformed = 0

    def setup(self, session: Any, clock: Clock) -> None:
        super().setup(session, clock)
        if session is not None:

            def arrival(sample: zenoh.Sample) -> tuple[int, bytes]:
                attachment = sample.attachment
                return time.time_ns(), attachment.to_bytes() if attachment else b""

            self.subscribe(session, self.topic.key, "sample", arrival)

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        from mbd.observers.ros2.wire import Attachment

        arrived_ns, raw = payload
        try:
            attachment = Attachment.decode(raw)
        except ValueError:
            self.malformed += 1
            if self.malformed <= 20:
                self.problems.append(f"a sample on {self.topic.key!r} has no rmw_zenoh attachment")
            return
        self.recent.append((at, self.measure(arrived_ns, attachment)))

    def measure(self, arrived_ns: int, attachment: Any) -> float:
        raise NotImplementedError

    def _trim(self, now: float) -> None:
        while self.recent and self.recent[0][0] < now - self.window:
            self.recent.popleft()

    def next_change(self, now: float) -> float:
        if not self.recent:
            return float("inf")
        return after(self.recent[0][0] + self.window)


class LossObserver(_AttachmentObserver):
    """``<observer kind="ros2-loss" connection="scan" max-loss="0.1" [window-ms="1000"]/>``:
    the share of messages lost (sequence gaps) in the window is at most ``max-loss``."""

    kind: ClassVar[str] = "ros2-loss"
    attributes: ClassVar[frozenset[str]] = _AttachmentObserver.attributes | {"max-loss"}

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.max_loss = self.number("max-loss", 0.0, minimum=0.0)
        if self.max_loss >= 1.0:
            raise self.error(f"max-loss={self.max_loss:g} must be below 1 (a share of the messages)")
        self.last_sequence: dict[bytes, int] = {}

    def measure(self, arrived_ns: int, attachment: Any) -> float:
        """The messages lost just before this one (0 when it follows its predecessor)."""
        previous = self.last_sequence.get(attachment.gid)
        self.last_sequence[attachment.gid] = attachment.sequence
        if previous is None or attachment.sequence <= previous:  # first seen, or the publisher restarted
            return 0.0
        return float(attachment.sequence - previous - 1)

    def read(self, now: float) -> Mapping[str, bool | None]:
        self._trim(now)
        if not self.recent:
            return {self.atoms[0]: None}
        lost = sum(m for _, m in self.recent)
        share = lost / (lost + len(self.recent))
        return {self.atoms[0]: share <= self.max_loss}


class LatencyObserver(_AttachmentObserver):
    """``<observer kind="ros2-latency" connection="scan" max-latency-ms="50"/>``: every message
    of the window arrived within ``max-latency-ms`` of its source timestamp."""

    kind: ClassVar[str] = "ros2-latency"
    attributes: ClassVar[frozenset[str]] = _AttachmentObserver.attributes | {"max-latency-ms"}

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        self.max_latency = self.number("max-latency-ms", positive=True) / 1000.0

    def measure(self, arrived_ns: int, attachment: Any) -> float:
        return float(arrived_ns - attachment.timestamp_ns) / 1e9

    def read(self, now: float) -> Mapping[str, bool | None]:
        self._trim(now)
        if not self.recent:
            return {self.atoms[0]: None}
        return {self.atoms[0]: max(m for _, m in self.recent) <= self.max_latency}


_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def field_path(text: str) -> tuple[str | int, ...]:
    """``ranges[0]`` -> ('ranges', 0); ``twist.linear.x`` -> ('twist', 'linear', 'x');
    ValueError for anything else."""
    steps: list[str | int] = []
    for part in text.split("."):
        match = _STEP.fullmatch(part)
        if not match:
            raise ValueError(f"field {text!r} is not a field path (such as ranges[0] or twist.linear.x)")
        steps.append(match.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return tuple(steps)


def field_value(msg: Any, path: tuple[str | int, ...]) -> float:
    """The number at ``path`` in a decoded message; ValueError when there is none."""
    value: Any = msg
    for step in path:
        if isinstance(step, int):
            try:
                value = value[step]
            except (IndexError, TypeError, KeyError):
                raise ValueError(f"no element [{step}]") from None
        else:
            if (
                step.startswith("_")
                or not hasattr(value, "__dataclass_fields__")
                or step not in value.__dataclass_fields__
            ):
                raise ValueError(f"no field {step!r}")
            value = getattr(value, step)
    if isinstance(value, bool) or not hasattr(value, "__float__") or isinstance(value, (str, bytes)):
        raise ValueError("the field is not a number")
    return float(value)


class FieldObserver(ValueObserver):
    """``<observer kind="ros2-value" connection="scan" field="ranges[0]" atom="obs_obstacle(l)"
    threshold="0.5" when="below" hysteresis="0.05"/>``: a field of the decoded message."""

    kind: ClassVar[str] = "ros2-value"
    attributes: ClassVar[frozenset[str]] = ValueObserver.attributes | _ROS

    def connection_key(self, connection: str, attribute: str = "key") -> str:
        """The topic's key, derived from the ROS 2 names (:func:`ros_topic`)."""
        return ros_topic(self, connection).key

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        if "connection" not in declaration.attributes:
            raise ModelError.at("<observer kind='ros2-value'> needs connection=\"...\"", declaration.location)
        super().__init__(declaration, model)
        self.topic = ros_topic(self, self.connection)
        self.key = self.topic.key
        try:
            self.field_steps = field_path(self.text("field"))
        except ValueError as bad:
            raise self.error(str(bad)) from None
        if self.magnitude:
            raise self.error("magnitude is for JSON vectors; name one field of the message")

    def on_event(self, at: float, kind: str, payload: Any) -> None:
        from mbd.observers.ros2.wire import deserialize

        try:
            number = field_value(deserialize(payload, self.topic.type), self.field_steps)
        except Exception as problem:  # a message of another shape is a problem, never a crash
            if len(self.problems) < 20:
                self.problems.append(f"sample on {self.key!r} skipped: {problem}")
            return
        self.last_value = number
        self.last_at = at
        self.reading(self.atoms[0], self.predicate.update(number), at)


class ServiceObserver(ProbeObserver):
    """``<observer kind="ros2-service" connection="count" period-ms="500" timeout-ms="300"/>``:
    the service (``ros-service``/``ros-type`` of the connection, or ``service``/``type``)
    answers a default request within the timeout."""

    kind: ClassVar[str] = "ros2-service"
    attributes: ClassVar[frozenset[str]] = ProbeObserver.attributes | {"service", "type", "domain"}

    def __init__(self, declaration: Declaration, model: Model | None = None) -> None:
        super().__init__(declaration, model)
        connection = self.optional("connection")
        self.service = ros_topic(self, connection, service=True)
        from mbd.observers.ros2.wire import message, serialize

        try:
            self.request = serialize(message(f"{self.service.type}_Request"), f"{self.service.type}_Request")
        except (ValueError, KeyError) as bad:
            raise self.error(str(bad)) from None
        self.session: Any = None

    def setup(self, session: Any, clock: Clock) -> None:
        self.session = session
        if session is None:
            Observer.setup(self, session, clock)
            return
        super().setup(session, clock)

    def probe(self) -> Outcome:
        from mbd.observers.ros2.wire import deserialize

        replies = self.session.get(self.service.key, payload=self.request, timeout=self.timeout)
        for reply in replies:
            sample = getattr(reply, "ok", None)
            if sample is None:
                return (False, f"{self.service.name} answered with an error")
            try:
                deserialize(sample.payload.to_bytes(), f"{self.service.type}_Response")
            except Exception as bad:
                return (False, f"{self.service.name} answered something else: {bad}")
            return (True, "")
        return (False, f"{self.service.name} did not answer within {self.timeout * 1000:g} ms")
