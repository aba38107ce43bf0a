"""Zenoh keys and CAN ids of the simulated robot stack, in one place.

The connection names are the SAM's (seed Definition 11, Figure 6.4); each event
connection travels on one Zenoh key, each method call is a Zenoh query on the
callee's queryable key, announced on ``<key>/@trace`` for the ``calls`` observer.
"""

from __future__ import annotations

__all__ = [
    "ENDPOINT_ENV",
    "CAN_PORT_ENV",
    "CAN_CHANNEL",
    "DEFAULT_CAN_PORT",
    "EVENT_KEYS",
    "CALL_KEYS",
    "SIM_CAMERA",
    "SIM_LASER",
    "SUPERVISOR_FINDINGS",
    "SUPERVISOR_EVENTS",
    "PLANNER_PLANS",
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
#: Environment variable naming the TCP port of the simulator's socketcand server.
CAN_PORT_ENV = "MBD_ROBOT_CAN_PORT"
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
}

#: Raw hardware links of the simulator (the camera's Firewire, the laser's serial line).
SIM_CAMERA = "sim/camera"
SIM_LASER = "sim/laser"

#: The supervisor's findings (seed Section 7.4) and all its events: each sample is one
#: JSON line of :func:`mbd.supervision.events.event_to_json`.
SUPERVISOR_FINDINGS = "robot/supervisor/findings"
SUPERVISOR_EVENTS = "robot/supervisor/events"
#: The planner's plans as they start and end (JSON: problem, plan, outcome, reason, ...).
PLANNER_PLANS = "robot/planner/plans"


def alive_key(component: str) -> str:
    """The liveliness token every service holds: ``robot/alive/<component>``."""
    return f"robot/alive/{component}"


def fault_key(target: str) -> str:
    """The fault-injection queryable of a service (``robot/MO/@fault``) or the simulator (``robot/sim/@fault``)."""
    return f"robot/{target}/@fault"


# CAN ids (11-bit) of the microcontrollers on the bus.
CAN_DRIVE_COMMAND = 0x100  # MO -> drive controller: 4 x int16 wheel speeds, mm/s
CAN_ENCODER_RESET = 0x101  # -> drive controller: reset the encoder circuit (hardware repair)
CAN_ENCODERS = 0x180  # drive controller -> : 4 x int16 encoder ticks since the last frame
CAN_SONAR_BASE = 0x200  # sonar controller -> : 0x200..0x205, 4 x uint16 ranges in mm each
CAN_SONAR_FRAMES = 6
CAN_KICK = 0x300  # KI -> kicker: 1 byte power 0..255
CAN_KICKER_STATUS = 0x380  # kicker -> : charged flag, capacitor volts (uint16)
