<?xml version="1.0" encoding="UTF-8"?>
<!-- The hardware and environment types of the seed's Section 7.3.
     Each rule holds while its component is not abnormal (not AB(self)).
     Structure rules that link components (motor_on(m) implies wheels_rotating(m),
     wheels_rotating(m) iff wheels_rotating(w), wheels_rotating(m) implies movement
     guarded by the environment) belong to the model that wires the parts together.
     Each type's prior is the fault probability of its components for ranking diagnoses
     (docs/ambiguity.md): hardware fails more rarely than software (0.01 by default),
     the environment (a blocked robot, an obstacle) more often. -->
<model name="hardware" format="1">
  <!-- A working motor is on exactly when it receives a drive command. -->
  <type name="motor" prior="0.002">
    <rule>drive_command(self) iff motor_on(self)</rule>
  </type>
  <!-- A working wheel encoder reports rotation exactly when its wheel rotates. -->
  <type name="encoder" prior="0.005">
    <rule>wheels_rotating(self) iff obs_wheels(self)</rule>
  </type>
  <!-- A working vision system reports movement exactly when the robot moves. -->
  <type name="vision" prior="0.005">
    <rule>movement iff obs_move(self)</rule>
  </type>
  <!-- A working laser range finder reports an obstacle exactly when one is in reach. -->
  <type name="laser" prior="0.003">
    <rule>obstacle iff obs_obstacle(self)</rule>
  </type>
  <!-- A normal environment: a robot that can move has no obstacle in reach. -->
  <type name="environment" prior="0.02">
    <rule>movement implies not obstacle</rule>
  </type>
</model>
