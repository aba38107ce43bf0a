"""The robot's services (seed Chapter 2, Figure 2.9 and Figure 6.4), each its own process.

Each module is runnable as ``python -m mbd.robot.services.<name>``, the name being
the component's in lower case: can, mo, so, ki, laser, ot, me, gl, wm, be, pl.
:mod:`mbd.robot.services.base` holds what they share.
"""

__all__: list[str] = []
