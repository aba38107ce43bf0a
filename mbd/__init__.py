"""mbd: model-based diagnosis and repair for robot control software, hardware and circuits.

The library in four calls::

    import mbd
    model = mbd.load_model("sam_models/robot.xml")        # read and check a model file
    diagnoser = mbd.Diagnoser(model)                       # compile once
    result = diagnoser.diagnose({"correct(MotionDelta)": False})
    result.diagnoses                                       # [['MO']]
"""

from typing import TYPE_CHECKING

from mbd.errors import (
    LauncherError,
    MbdError,
    ModelError,
    ObservationError,
    RepairError,
    RuleSyntaxError,
    StackError,
    StackUnavailableError,
    UsageError,
)
from mbd.lazy import lazy_exports

if TYPE_CHECKING:
    from mbd.logic.theory import Theory
    from mbd.models.compiler import compile_model
    from mbd.models.model import Component, Connection, Dependency, Model
    from mbd.models.observations import load_observations
    from mbd.models.reader import load_model
    from mbd.search.diagnose import Diagnoser, DiagnosisResult, diagnose

# The engine is imported on first use (mbd.lazy): a process that needs one corner of mbd
# (a robot service reading its security settings) does not pay for the reader, the
# provers and the search.
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Theory": "mbd.logic.theory",
        "compile_model": "mbd.models.compiler",
        "Component": "mbd.models.model",
        "Connection": "mbd.models.model",
        "Dependency": "mbd.models.model",
        "Model": "mbd.models.model",
        "load_observations": "mbd.models.observations",
        "load_model": "mbd.models.reader",
        "Diagnoser": "mbd.search.diagnose",
        "DiagnosisResult": "mbd.search.diagnose",
        "diagnose": "mbd.search.diagnose",
    },
)

__all__ = [
    "MbdError",
    "ModelError",
    "ObservationError",
    "RepairError",
    "RuleSyntaxError",
    "StackError",
    "StackUnavailableError",
    "LauncherError",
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

__version__ = "0.4.0"
