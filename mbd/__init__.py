"""mbd: model-based diagnosis and repair for robot control software, hardware and circuits.

The library in four calls::

    import mbd
    model = mbd.load_model("sam_models/robot.xml")        # read and check a model file
    diagnoser = mbd.Diagnoser(model)                       # compile once
    result = diagnoser.diagnose({"correct(MotionDelta)": False})
    result.diagnoses                                       # [['MO']]
"""

from mbd.errors import (
    MbdError,
    ModelError,
    ObservationError,
    RepairError,
    RuleSyntaxError,
    StackUnavailableError,
    UsageError,
)
from mbd.logic.theory import Theory
from mbd.models.compiler import compile_model
from mbd.models.model import Component, Connection, Dependency, Model
from mbd.models.observations import load_observations
from mbd.models.reader import load_model
from mbd.search.diagnose import Diagnoser, DiagnosisResult, diagnose

__all__ = [
    "MbdError",
    "ModelError",
    "ObservationError",
    "RepairError",
    "RuleSyntaxError",
    "StackUnavailableError",
    "UsageError",
    "Theory",
    "Model",
    "Component",
    "Connection",
    "Dependency",
    "load_model",
    "compile_model",
    "load_observations",
    "Diagnoser",
    "DiagnosisResult",
    "diagnose",
]

__version__ = "0.1.0"
