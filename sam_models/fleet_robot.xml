<?xml version="1.0" encoding="UTF-8"?>
<!-- A small robot of three services of the simulated stack (CAN, MO, WM: the bus, the motion
     service and the world model), for fleets of many robots on one machine (docs/fleet.md):
     mbd robot with this model and a namespace.  Its observers watch the
     three event connections only, so robots on one host never count each other's processes. -->
<model name="fleet-robot" format="1">
  <component name="CAN" processes="1">
    <output connection="CAN_1"/>
  </component>
  <component name="MO" processes="1">
    <output connection="MotionDelta"><input connection="CAN_1"/></output>
  </component>
  <component name="WM" processes="1">
    <output connection="WorldState"><input connection="MotionDelta"/></output>
  </component>

  <connection name="CAN_1" kind="event" key="robot/can/rx" rate-hz="20"/>
  <connection name="MotionDelta" kind="event" key="robot/motion/delta" rate-hz="10"/>
  <connection name="WorldState" kind="event" key="robot/world/state" rate-hz="10"/>

  <dependency component="MO" on="CAN" strength="strong"/>
  <dependency component="WM" on="MO" strength="weak"/>

  <observer kind="periodic" connection="CAN_1" period-ms="400"/>
  <observer kind="periodic" connection="MotionDelta" period-ms="600"/>
  <observer kind="periodic" connection="WorldState" period-ms="600"/>

  <repair>
    <budget restarts="10" within-s="600"/>
    <stop timeout-s="2"/>
    <start ready-timeout-s="30"/>
  </repair>

  <launch component="CAN" command="python -m mbd.robot.services.can" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="MO" command="python -m mbd.robot.services.mo" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="WM" command="python -m mbd.robot.services.wm" stop-timeout-s="2" ready-timeout-s="30"/>
</model>
