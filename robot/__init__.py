"""The simulated robot stack the supervisor attaches to (docs/robot.md).

:mod:`mbd.robot.sim` the simulated hardware and world, :mod:`mbd.robot.services` one
process per SAM component, :mod:`mbd.robot.launcher` starts and serves them,
:mod:`mbd.robot.faults` injects faults, :mod:`mbd.robot.cli` the ``mbd robot`` and
``mbd inject`` commands.
"""

__all__: list[str] = []
