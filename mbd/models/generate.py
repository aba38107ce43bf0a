"""Generated software architecture models, for benchmarks and scale tests.

:func:`layered_sam` builds a SAM (Definition 11) of n components, each with one
output connection fed by up to ``fan_in`` outputs of recent components (a
layered data-flow architecture); :func:`simulate_faults` gives the
observations such a system shows when some components fail: a faulty
component's output is wrong, and so is every output computed from a wrong one.
"""

from __future__ import annotations

import random

from mbd.models.model import Component, Connection, Model, Output

__all__ = ["layered_sam", "simulate_faults"]


def layered_sam(n: int, seed: int = 0, fan_in: int = 3, window: int = 40) -> Model:
    """A random layered SAM with ``n`` components ``C0..C{n-1}``."""
    rng = random.Random(seed)
    model = Model(name=f"layered-{n}", source="<generated>")
    for i in range(n):
        low = max(0, i - window)
        k = rng.randint(0, min(fan_in, i - low))
        inputs = tuple(f"e{j}" for j in sorted(rng.sample(range(low, i), k)))
        model.components[f"C{i}"] = Component(name=f"C{i}", processes=1, outputs=(Output(f"e{i}", inputs),))
        model.connections[f"e{i}"] = Connection(f"e{i}")
    return model


def simulate_faults(model: Model, faulty: set[str], observe: float = 1.0, seed: int = 0) -> dict[str, bool]:
    """Observations of ``model`` with the components in ``faulty`` failing.

    Each connection is observed with probability ``observe`` (the faulty
    components' own outputs always are); process counts are all correct.
    """
    rng = random.Random(seed)
    good: dict[str, bool] = {}
    observations: dict[str, bool] = {}
    for component in model.components.values():
        for output in component.outputs:
            value = component.name not in faulty and all(good.get(e, True) for e in output.inputs)
            good[output.connection] = value
            if component.name in faulty or rng.random() < observe:
                observations[f"correct({output.connection})"] = value
    for name in model.components:
        observations[f"correct_processes({name})"] = True
    return observations
