"""Prior fault probabilities of components (GDE's ``p(c)``, de Kleer and Williams 1987).

A component's prior is, first found of:

1. its ``prior="P"`` attribute (0 < P < 1);
2. its type's ``prior`` (``<type name="motor" prior="0.002">``; the shipped hardware
   library :file:`mbd/library/hardware.xml` declares one for each of its types,
   the environment among them);
3. a default by kind: :data:`SOFTWARE_PRIOR` for a SAM (software) component,
   :data:`GATE_PRIOR` for a built-in gate, :data:`VALUE_PRIOR` for an adder or
   multiplier, :data:`TYPED_PRIOR` for a user type without a prior.

Components fail independently of each other (GDE's assumption): the prior of a
fault set ``F`` is ``prod(p(c), c in F) * prod(1 - p(c), c not in F)``.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from mbd.models.model import GATE_TYPES, VALUE_TYPES, Model

__all__ = [
    "SOFTWARE_PRIOR",
    "GATE_PRIOR",
    "VALUE_PRIOR",
    "TYPED_PRIOR",
    "priors_of",
    "prior_of_set",
    "log_prior_weights",
]

#: A software component (a SAM component: a process that can crash or hang).
SOFTWARE_PRIOR = 0.01
#: A gate of a circuit (ISCAS, DXC): GDE's uniform small prior.
GATE_PRIOR = 0.001
#: An adder or multiplier (the seed's Section 6.1.2 polybox).
VALUE_PRIOR = 0.01
#: A component of a user type that declares no prior.
TYPED_PRIOR = 0.01


def priors_of(model: Model) -> dict[str, float]:
    """Every component's prior fault probability, by name (see the module docstring)."""
    out: dict[str, float] = {}
    for name, component in model.components.items():
        explicit = component.attributes.get("prior")
        if explicit is not None and explicit.strip():
            out[name] = float(explicit)  # checked by the reader: 0 < P < 1
            continue
        ctype = component.type
        if ctype is None:
            out[name] = SOFTWARE_PRIOR
        elif ctype in GATE_TYPES:
            out[name] = GATE_PRIOR
        elif ctype in VALUE_TYPES:
            out[name] = VALUE_PRIOR
        else:
            typedef = model.types.get(ctype)
            out[name] = typedef.prior if typedef is not None and typedef.prior is not None else TYPED_PRIOR
    return out


def log_prior_weights(priors: Sequence[float]) -> tuple[float, list[float]]:
    """``(log P(no fault), [log(p/(1-p)) per component])``: log P(F) is the first plus
    the sum of the second over F (sums of logs keep tiny circuit priors exact)."""
    base = sum(math.log1p(-p) for p in priors)
    return base, [math.log(p) - math.log1p(-p) for p in priors]


def prior_of_set(faulty: frozenset[str] | set[str], priors: Mapping[str, float]) -> float:
    """The prior of exactly ``faulty`` being abnormal, the rest normal (independent faults)."""
    value = 1.0
    for name, p in priors.items():
        value *= p if name in faulty else 1.0 - p
    return value
