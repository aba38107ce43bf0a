<?xml version="1.0" encoding="UTF-8"?>
<!-- The seed's Section 7.3: motor m, wheel encoder w, vision v and the environment env. -->
<model name="drive-vision" format="1">
  <include library="hardware"/>
  <component name="m" type="motor"/>
  <component name="w" type="encoder"/>
  <component name="v" type="vision"/>
  <component name="env" type="environment"/>
  <!-- a switched-on motor turns the wheels; motor and encoder share the axis -->
  <rule>motor_on(m) implies wheels_rotating(m)</rule>
  <rule>wheels_rotating(m) iff wheels_rotating(w)</rule>
  <!-- unless the environment interferes, turning wheels move the robot -->
  <rule component="env">wheels_rotating(m) implies movement</rule>
</model>
