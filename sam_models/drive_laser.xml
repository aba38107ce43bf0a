<?xml version="1.0" encoding="UTF-8"?>
<!-- The seed's Section 7.3 with the laser range finder l added. -->
<model name="drive-laser" format="1">
  <include href="drive_vision.xml"/>
  <component name="l" type="laser"/>
</model>
