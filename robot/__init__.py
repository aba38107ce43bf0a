"""The simulated robot stack the supervisor attaches to (docs/robot.md).

:mod:`robot.sim` the simulated hardware and world, :mod:`robot.services` one
process per SAM component, :mod:`robot.launcher` starts and serves them,
:mod:`robot.faults` injects faults, :mod:`robot.cli` the ``mbd robot`` and
``mbd inject`` commands.
"""

__all__: list[str] = []
