"""Zenoh keys and CAN ids of the simulated robot stack, in one place.

The connection names are the SAM's (seed Definition 11, Figure 6.4); each event
connection travels on one Zenoh key, each method call is a Zenoh query on the
callee's queryable key, announced on ``<key>/@trace`` for the ``calls`` observer.
"""

from __future__ import annotations

from mbd.security import AccessKeys
from mbd.security.zenoh_config import ServiceKeys

__all__ = [
    "ACCESS",
    "SERVICES",
    "CAN_HOST_ENV",
    "PROCESSES_KEY",
    "ENDPOINT_ENV",
    "CAN_PORT_ENV",
    "SIMULATION_ENV",
    "CAN_CHANNEL",
    "DEFAULT_CAN_PORT",
    "EVENT_KEYS",
    "CALL_KEYS",
    "SIM_CAMERA",
    "SIM_LASER",
    "SUPERVISOR_FINDINGS",
    "SUPERVISOR_EVENTS",
    "FLEET_FINDINGS",
    "PLANNER_PLANS",
    "OBSERVERS_PREFIX",
    "alive_key",
    "fault_key",
    "CAN_DRIVE_COMMAND",
    "CAN_ENCODER_RESET",
    "CAN_ENCODERS",
    "CAN_SONAR_BASE",
    "CAN_SONAR_FRAMES",
    "CAN_KICK",
    "CAN_KICKER_STATUS",
]

#: Environment variable naming the Zenoh endpoint every process of the stack uses.
ENDPOINT_ENV = "MBD_ROBOT_ENDPOINT"
#: Environment variable that is ``1`` when the stack runs in simulation: only then do the
#: services and the simulator serve their fault hooks (``robot/<target>/@fault``).
SIMULATION_ENV = "MBD_ROBOT_SIMULATION"
#: Environment variable naming the TCP port of the simulator's socketcand server.
CAN_PORT_ENV = "MBD_ROBOT_CAN_PORT"
#: Environment variable naming the host of the socketcand server (default 127.0.0.1).
CAN_HOST_ENV = "MBD_ROBOT_CAN_HOST"
CAN_CHANNEL = "vcan0"
DEFAULT_CAN_PORT = 29536  # socketcand's own default port

#: Event connections: name -> key.
EVENT_KEYS = {
    "CAN_1": "robot/can/rx",
    "MotionDelta": "robot/motion/delta",
    "SonarScan": "robot/sonar/scan",
    "KickerStatus": "robot/kicker/status",
    "LaserScan": "robot/laser/scan",
    "ObjectMeasurement": "robot/vision/objects",
    "VisualMotion": "robot/vision/motion",
    "GoalMeasurement": "robot/goals",
    "WorldState": "robot/world/state",
}
#: Method-call connections: name -> the callee's queryable key.
CALL_KEYS = {
    "MotorSpeeds": "robot/can/send",
    "DriveCommand": "robot/motion/drive",
    "Action": "robot/behaviour/execute",
    "Kick": "robot/kicker/kick",
    "ResetEncoders": "robot/motion/reset_encoders",
    "LaserSweep": "robot/laser/sweep",
}

#: Raw hardware links of the simulator (the camera's Firewire, the laser's serial line).
SIM_CAMERA = "sim/camera"
SIM_LASER = "sim/laser"

#: The supervisor's findings (seed Section 7.4) and all its events: each sample is one
#: JSON line of :func:`mbd.events.event_to_json`.
SUPERVISOR_FINDINGS = "robot/supervisor/findings"
SUPERVISOR_EVENTS = "robot/supervisor/events"
#: Every robot's findings on a fleet's network, seen from a session without a namespace
#: (``NAME/robot/supervisor/findings``: ``NAME`` is the robot that found it, docs/fleet.md).
FLEET_FINDINGS = "*/robot/supervisor/findings"
#: The planner's plans as they start and end (JSON: problem, plan, outcome, reason, ...).
PLANNER_PLANS = "robot/planner/plans"


#: The launcher publishes every component's process count here (for observers on other hosts).
PROCESSES_KEY = "robot/launcher/processes"

#: Where the hub's observer agent answers (``/state``) and publishes (``/changes``): observers/agent.py.
OBSERVERS_PREFIX = "robot/observers"


def alive_key(component: str) -> str:
    """The liveliness token every service holds: ``robot/alive/<component>``."""
    return f"robot/alive/{component}"


def fault_key(target: str) -> str:
    """The fault-injection queryable of a service (``robot/MO/@fault``) or the simulator (``robot/sim/@fault``)."""
    return f"robot/{target}/@fault"


def _service(
    component: str,
    publish: tuple[str, ...] = (),
    serve: tuple[str, ...] = (),
    call: tuple[str, ...] = (),
    traced: tuple[str, ...] = (),
) -> ServiceKeys:
    """A service's keys: its events, its methods and fault hook, its token, its calls (those of
    ``traced`` announced on ``<key>/@trace``)."""
    return ServiceKeys(
        publish=(*publish, *(f"{key}/@trace" for key in traced)),
        serve=(*serve, fault_key(component)),
        tokens=(alive_key(component),),
        call=call,
    )


#: What each service's own identity (``service-<component>``) may do on the hub, beyond reading:
#: put on its own event keys, serve its own methods and fault hook, hold its own token, call the
#: methods it calls.  ``sim`` is the simulator (the hardware's links).  Another service's key is
#: refused by the hub (docs/security.md).
SERVICES = {
    "CAN": _service("CAN", publish=(EVENT_KEYS["CAN_1"],), serve=(CALL_KEYS["MotorSpeeds"],)),
    "MO": _service(
        "MO",
        publish=(EVENT_KEYS["MotionDelta"],),
        serve=(CALL_KEYS["DriveCommand"], CALL_KEYS["ResetEncoders"]),
        call=(CALL_KEYS["MotorSpeeds"],),
        traced=(CALL_KEYS["MotorSpeeds"],),
    ),
    "SO": _service("SO", publish=(EVENT_KEYS["SonarScan"],)),
    "KI": _service(
        "KI", publish=(EVENT_KEYS["KickerStatus"],), serve=(CALL_KEYS["Kick"],), call=(CALL_KEYS["MotorSpeeds"],)
    ),
    "LASER": _service("LASER", publish=(EVENT_KEYS["LaserScan"],), serve=(CALL_KEYS["LaserSweep"],)),
    "OT": _service("OT", publish=(EVENT_KEYS["ObjectMeasurement"],)),
    "ME": _service("ME", publish=(EVENT_KEYS["VisualMotion"],)),
    "GL": _service("GL", publish=(EVENT_KEYS["GoalMeasurement"],)),
    "WM": _service("WM", publish=(EVENT_KEYS["WorldState"],)),
    "BE": _service(
        "BE",
        serve=(CALL_KEYS["Action"],),
        call=(CALL_KEYS["Kick"], CALL_KEYS["DriveCommand"]),
        traced=(CALL_KEYS["Kick"], CALL_KEYS["DriveCommand"]),
    ),
    "PL": _service("PL", publish=(PLANNER_PLANS,), call=(CALL_KEYS["Action"],), traced=(CALL_KEYS["Action"],)),
    "sim": ServiceKeys(publish=(SIM_CAMERA, SIM_LASER, "sim/truth"), serve=(fault_key("sim"),)),
}

#: Who may do what on the stack's hub (Zenoh access control, :mod:`mbd.security.zenoh_config`):
#: the launcher (``stack``) everything it uses; each service what :data:`SERVICES` gives it; every identity reads the data, the
#: liveliness tokens and the launcher's read-only queryables; only the control
#: identities may query the launcher's operations, the fault queryables and the
#: repair action of the model (``<action kind="query">``: MO's encoder reset), the
#: active test of the model (``<test kind="query">``: LASER's sweep), and
#: publish and serve under ``robot/supervisor/`` (events, findings, health).
ACCESS = AccessKeys(
    stack=("robot/**", "sim/**", "robot/**/@trace", "robot/*/@fault"),
    data=("robot/**", "sim/**", "robot/**/@trace"),
    liveliness=("robot/alive/**", "robot/supervisor/alive"),
    read_queries=(
        "robot/launcher/components",
        "robot/launcher/status",
        "robot/launcher/identity",
        "robot/supervisor/health",
        "robot/supervisor/history/show",
        "robot/observers/state",
    ),
    control=(
        "robot/launcher/*",
        "robot/*/@fault",
        "robot/motion/reset_encoders",  # and the repair action
        "robot/supervisor/history/reset",
        "robot/laser/sweep",
    ),  # and the active test
    supervisor=("robot/supervisor/**",),
    services=SERVICES,
)


# CAN ids (11-bit) of the microcontrollers on the bus.
CAN_DRIVE_COMMAND = 0x100  # MO -> drive controller: 4 x int16 wheel speeds, mm/s
CAN_ENCODER_RESET = 0x101  # -> drive controller: reset the encoder circuit (hardware repair)
CAN_ENCODERS = 0x180  # drive controller -> : 4 x int16 encoder ticks since the last frame
CAN_SONAR_BASE = 0x200  # sonar controller -> : 0x200..0x205, 4 x uint16 ranges in mm each
CAN_SONAR_FRAMES = 6
CAN_KICK = 0x300  # KI -> kicker: 1 byte power 0..255
CAN_KICKER_STATUS = 0x380  # kicker -> : charged flag, capacitor volts (uint16)
