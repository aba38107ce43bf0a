"""Shared helpers of the observer tests: declarations and a small model."""

from __future__ import annotations

from mbd.models.model import Component, Connection, Declaration, Location, Model, Output

__all__ = ["declaration", "robot_model", "MODEL_FILE"]

MODEL_FILE = "sam_models/test.xml"


def declaration(kind: str, line: int = 7, /, **attributes: str) -> Declaration:
    """An ``<observer kind=...>`` declaration; ``period_ms`` is written ``period-ms``."""
    attrs = {"kind": kind}
    attrs.update({name.replace("_", "-"): value for name, value in attributes.items()})
    return Declaration("observer", attrs, location=Location(MODEL_FILE, line))


def robot_model(*observers: Declaration) -> Model:
    """A two-component SAM with keys on its connections, declaring ``observers``."""
    return Model(
        name="test",
        source=MODEL_FILE,
        components={
            "CAN": Component("CAN", processes=1, outputs=(Output("CAN_1"),)),
            "MO": Component("MO", processes=1, outputs=(Output("MotionDelta", ("CAN_1",)), Output("Odometry"))),
            "BE": Component("BE", processes=2, outputs=(Output("SetVelocity"),)),
        },
        connections={
            "CAN_1": Connection("CAN_1"),
            "MotionDelta": Connection("MotionDelta", key="test/motion/delta"),
            "Odometry": Connection("Odometry", key="test/motion/odometry"),
            "SetVelocity": Connection("SetVelocity", kind="call", key="test/motion/set_velocity"),
        },
        observers=list(observers),
        declarations=[
            Declaration("launch", {"component": "MO", "command": "python -m mbd.robot.services.mo"}),
            Declaration("launch", {"component": "BE", "command": "python -m mbd.robot.services.be", "processes": "2"}),
        ],
    )
