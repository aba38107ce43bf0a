<?xml version="1.0" encoding="UTF-8"?>
<!-- The software architecture model of the seed's Figure 6.4 (Section 6.2):
     the robot's services, the connections they produce and consume, and
     their dependencies.  Restart sets (Section 6.4 and the experiments of 6.5):
       MO    -> MO, BE
       LASER -> LASER, GL, BE
       WM    -> WM
       CAN   -> CAN, MO, SO, KI, BE
-->
<model name="robot" format="1">
  <!-- hardware access -->
  <component name="CAN" processes="1">
    <output connection="CAN_1"/>   <!-- motor and encoder frames, for MO -->
    <output connection="CAN_2"/>   <!-- sonar frames, for SO -->
    <output connection="CAN_3"/>   <!-- kicker frames, for KI -->
  </component>
  <component name="LASER" processes="1">
    <output connection="LaserScan"/>
  </component>
  <!-- services on top of the hardware -->
  <component name="MO" processes="1">
    <output connection="MotionDelta"><input connection="CAN_1"/></output>
  </component>
  <component name="SO" processes="1">
    <output connection="SonarData"><input connection="CAN_2"/></output>
  </component>
  <component name="KI" processes="1">
    <output connection="KickerStatus"><input connection="CAN_3"/></output>
  </component>
  <component name="OT" processes="2">
    <output connection="ObjectMeasurement"/>
  </component>
  <component name="GL" processes="1">
    <output connection="GoalPosition"><input connection="LaserScan"/></output>
  </component>
  <component name="WM" processes="1">
    <output connection="WorldState">
      <input connection="MotionDelta"/>
      <input connection="ObjectMeasurement"/>
      <input connection="GoalPosition"/>
      <input connection="SonarData"/>
    </output>
  </component>
  <component name="BE" processes="1">
    <output connection="DriveCall"><input connection="WorldState"/></output>
    <output connection="KickCall"><input connection="WorldState"/></output>
  </component>
  <component name="PL" processes="1">
    <output connection="ActionCall"><input connection="WorldState"/></output>
  </component>

  <connection name="CAN_1" kind="event"/>
  <connection name="CAN_2" kind="event"/>
  <connection name="CAN_3" kind="event"/>
  <connection name="LaserScan" kind="event"/>
  <connection name="MotionDelta" kind="event"/>
  <connection name="SonarData" kind="event"/>
  <connection name="KickerStatus" kind="event"/>
  <connection name="ObjectMeasurement" kind="event"/>
  <connection name="GoalPosition" kind="event"/>
  <connection name="WorldState" kind="event"/>
  <connection name="DriveCall" kind="call"/>
  <connection name="KickCall" kind="call"/>
  <connection name="ActionCall" kind="call"/>

  <!-- strong: restarting `on` requires restarting `component` -->
  <dependency component="MO" on="CAN" strength="strong"/>
  <dependency component="SO" on="CAN" strength="strong"/>
  <dependency component="KI" on="CAN" strength="strong"/>
  <dependency component="BE" on="MO" strength="strong"/>
  <dependency component="BE" on="KI" strength="strong"/>
  <dependency component="GL" on="LASER" strength="strong"/>
  <dependency component="BE" on="GL" strength="strong"/>
  <!-- weak: no restart forced, but start order respected -->
  <dependency component="WM" on="OT" strength="weak"/>
  <dependency component="WM" on="GL" strength="weak"/>
  <dependency component="WM" on="MO" strength="weak"/>
  <dependency component="WM" on="SO" strength="weak"/>
  <dependency component="BE" on="WM" strength="weak"/>
  <dependency component="PL" on="WM" strength="weak"/>
  <dependency component="PL" on="BE" strength="weak"/>
</model>
