"""Circuit-scale diagnosis tools: netlists, simulation, scenario generation, DXC scoring."""

__all__: list[str] = []
