<?xml version="1.0" encoding="UTF-8"?>
<!-- A user's own stack: three plain programs (two Python scripts and a shell script), no
     robot, no Zenoh.  `mbd supervise` with its launch option starts them,
     watches their processes and, when one dies, restarts what the diagnosis and the
     dependencies say: the sensor and the filter that cannot run without it (strong), not the
     logger (weak).  docs/supervisor.md walks through it. -->
<model name="user-pipeline" format="1">
  <component name="sensor" processes="1"/>
  <component name="filter" processes="1"/>
  <component name="logger" processes="1"/>

  <dependency component="filter" on="sensor" strength="strong"/>
  <dependency component="logger" on="filter" strength="weak"/>

  <!-- each component runs one process, found by its command line -->
  <observer kind="processes" component="sensor" pattern="(^| )sensor\.py( |$)" period-ms="200" grace-ms="0"/>
  <observer kind="processes" component="filter" pattern="(^| )filter\.py( |$)" period-ms="200" grace-ms="0"/>
  <observer kind="processes" component="logger" pattern="(^| )logger\.sh( |$)" period-ms="200" grace-ms="0"/>

  <repair>
    <budget restarts="5" within-s="600"/>
    <stop timeout-s="2"/>
    <start ready-timeout-s="10"/>
  </repair>

  <launch component="sensor" command="python sensor.py" cwd="." ready="alive:0.3"/>
  <launch component="filter" command="python filter.py" cwd="." ready="alive:0.3"/>
  <launch component="logger" command="sh logger.sh" cwd="." ready="alive:0.3"/>
</model>
