"""The simulated Middle-Size-League robot and its world (seed Chapter 2 and Section 7.2).

:mod:`mbd.robot.sim.world` holds the field, the ball, goals and obstacles and the
robot's omnidirectional drive; :mod:`mbd.robot.sim.sensors` the camera, the laser
range finder and the sonar ring; :mod:`mbd.robot.sim.controllers` the
microcontrollers on the CAN bus; :mod:`mbd.robot.sim.socketcand` serves that bus in
the socketcand protocol; :mod:`mbd.robot.sim.server` is the simulator process.
"""

__all__: list[str] = []
