<?xml version="1.0" encoding="UTF-8"?>
<!-- The Figure 6.4 robot with a repair policy and launch descriptions (docs/repair.md).
     Every service here is a stand-in process that waits for a signal, so the
     repair executor can be tried without the simulated robot:
       mbd repair-plan sam_models/robot_repair.xml sam_models/obs/mo_deadlock.json
     The robot stack's own launch file describes the real services the same way. -->
<model name="robot" format="1">
  <include href="robot.xml"/>

  <repair>
    <!-- the whole stack: at most 5 repairs in any 10 minutes (OTP intensity/period) -->
    <budget restarts="5" within-s="600"/>
    <!-- the motion service: at most 3 restarts in any minute, retries included -->
    <budget component="MO" restarts="3" within-s="60"/>
    <budget component="CAN" restarts="2" within-s="60"/>
    <stop timeout-s="2"/>                           <!-- SIGTERM, 2 s, then SIGKILL -->
    <stop component="CAN" timeout-s="5"/>           <!-- the CAN service parks the motors first -->
    <start ready-timeout-s="10"/>
    <start component="LASER" ready-timeout-s="30"/> <!-- the laser spins up slowly -->
    <!-- when a budget is spent: stop the drive side, then what was being repaired -->
    <safe-action kind="stop" components="BE MO"/>
    <safe-action kind="stop-restart-set"/>
  </repair>

  <launch component="CAN"   command="python -c 'import signal; signal.pause()'" ready="alive:0.3" stop-timeout-s="5"/>
  <launch component="LASER" command="python -c 'import signal; signal.pause()'" ready="alive:0.3"/>
  <launch component="MO"    command="python -c 'import signal; signal.pause()'" ready="alive:0.3">
    <env name="MBD_SERVICE" value="motion"/>
  </launch>
  <launch component="SO"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
  <launch component="KI"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
  <!-- OT runs two processes: a tracker and its camera grabber -->
  <launch component="OT"    command="python -c" processes="2" ready="alive:0.3">
    <arg>import subprocess, sys, signal; subprocess.Popen([sys.executable, '-c', 'import signal; signal.pause()']); signal.pause()</arg>
  </launch>
  <launch component="GL"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
  <launch component="WM"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
  <launch component="BE"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
  <launch component="PL"    command="python -c 'import signal; signal.pause()'" ready="alive:0.2"/>
</model>
