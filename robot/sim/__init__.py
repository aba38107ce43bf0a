"""The simulated Middle-Size-League robot and its world (seed Chapter 2 and Section 7.2).

:mod:`robot.sim.world` holds the field, the ball, goals and obstacles and the
robot's omnidirectional drive; :mod:`robot.sim.sensors` the camera, the laser
range finder and the sonar ring; :mod:`robot.sim.controllers` the
microcontrollers on the CAN bus; :mod:`robot.sim.socketcand` serves that bus in
the socketcand protocol; :mod:`robot.sim.server` is the simulator process.
"""

__all__: list[str] = []
