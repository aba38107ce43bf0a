<?xml version="1.0" encoding="UTF-8"?>
<!-- The simulated Middle-Size-League robot of robot/ (issue 6): its software architecture
     (seed Definition 11, Figure 6.4, plus the camera movement estimator ME of Section 7.2),
     coupled with the hardware and environment model of Section 7.3, its observers, and how
     the launcher runs each service.  Run it with `mbd robot`; watch it with
     `mbd observe sam_models/msl.xml`. -->
<model name="msl-robot" format="1">
  <include library="hardware"/>

  <!-- ============ software architecture model (SAM) ============ -->
  <!-- in(x, e) lists the inputs without which x does not produce e: each service
       publishes an output only while those inputs are fresh (robot/services/base.py). -->
  <component name="CAN" processes="1">
    <output connection="CAN_1"/>
  </component>
  <component name="MO" processes="1">
    <output connection="MotionDelta"><input connection="CAN_1"/></output>
    <output connection="MotorSpeeds"><input connection="CAN_1"/></output>
  </component>
  <component name="SO" processes="1">
    <output connection="SonarScan"><input connection="CAN_1"/></output>
  </component>
  <component name="KI" processes="1">
    <output connection="KickerStatus"><input connection="CAN_1"/></output>
  </component>
  <component name="LASER" processes="1">
    <output connection="LaserScan"/>
  </component>
  <component name="OT" processes="1">
    <output connection="ObjectMeasurement"/>
  </component>
  <component name="ME" processes="1">
    <output connection="VisualMotion"/>
  </component>
  <component name="GL" processes="1">
    <output connection="GoalMeasurement"><input connection="LaserScan"/></output>
  </component>
  <component name="WM" processes="1">
    <output connection="WorldState"><input connection="MotionDelta"/></output>
  </component>
  <component name="BE" processes="1">
    <output connection="DriveCommand"><input connection="WorldState"/></output>
  </component>
  <component name="PL" processes="1">
    <output connection="Action"><input connection="WorldState"/></output>
  </component>

  <!-- rate-hz: the rate the service produces the connection at (read by tests/robot; the
       engine ignores it); the observers' periods leave room for a loaded machine. -->
  <connection name="CAN_1" kind="event" key="robot/can/rx" rate-hz="20"/>
  <connection name="MotionDelta" kind="event" key="robot/motion/delta" rate-hz="10"/>
  <connection name="MotorSpeeds" kind="call" key="robot/can/send" rate-hz="10"/>
  <connection name="SonarScan" kind="event" key="robot/sonar/scan" rate-hz="10"/>
  <connection name="KickerStatus" kind="event" key="robot/kicker/status" rate-hz="10"/>
  <connection name="LaserScan" kind="event" key="robot/laser/scan" rate-hz="10"/>
  <connection name="ObjectMeasurement" kind="event" key="robot/vision/objects" rate-hz="10"/>
  <connection name="VisualMotion" kind="event" key="robot/vision/motion" rate-hz="10"/>
  <connection name="GoalMeasurement" kind="event" key="robot/goals" rate-hz="10"/>
  <connection name="WorldState" kind="event" key="robot/world/state" rate-hz="10"/>
  <connection name="DriveCommand" kind="call" key="robot/motion/drive" rate-hz="10"/>
  <connection name="Action" kind="call" key="robot/behaviour/execute" rate-hz="10"/>

  <!-- Restart sets (seed Section 6.5): MO needs BE; LASER needs GL and BE; WM nothing
       else; CAN needs MO, SO, KI and what depends on them (BE). -->
  <dependency component="BE" on="MO" strength="strong"/>
  <dependency component="GL" on="LASER" strength="strong"/>
  <dependency component="BE" on="LASER" strength="strong"/>
  <dependency component="MO" on="CAN" strength="strong"/>
  <dependency component="SO" on="CAN" strength="strong"/>
  <dependency component="KI" on="CAN" strength="strong"/>
  <dependency component="BE" on="KI" strength="strong"/>
  <dependency component="WM" on="MO" strength="weak"/>
  <dependency component="WM" on="OT" strength="weak"/>
  <dependency component="WM" on="GL" strength="weak"/>
  <dependency component="BE" on="WM" strength="weak"/>
  <dependency component="PL" on="WM" strength="weak"/>
  <dependency component="PL" on="BE" strength="weak"/>

  <!-- ============ hardware and environment (seed Section 7.3) ============ -->
  <component name="m" type="motor"/>
  <component name="w" type="encoder"/>
  <component name="v" type="vision"/>
  <component name="l" type="laser"/>
  <component name="env" type="environment"/>
  <rule>motor_on(m) implies wheels_rotating(m)</rule>
  <rule>wheels_rotating(m) iff wheels_rotating(w)</rule>
  <rule component="env">wheels_rotating(m) implies movement</rule>
  <!-- "For each actuator a similar rule": in a normal environment the robot moves only
       by its own wheels (nobody carries it).  With it a hung encoder is told apart from a
       dead motor, as in the seed's Section 7.2 reasoning. -->
  <rule component="env">movement implies wheels_rotating(m)</rule>

  <!-- ============ observers (docs/observers.md) ============ -->
  <observer kind="periodic" connection="CAN_1" period-ms="250"/>
  <observer kind="periodic" connection="MotionDelta" period-ms="400"/>
  <observer kind="calls" connection="MotorSpeeds" period-ms="400"/>
  <observer kind="periodic" connection="SonarScan" period-ms="400"/>
  <observer kind="periodic" connection="KickerStatus" period-ms="400"/>
  <observer kind="periodic" connection="LaserScan" period-ms="400"/>
  <observer kind="periodic" connection="ObjectMeasurement" period-ms="400"/>
  <observer kind="periodic" connection="VisualMotion" period-ms="400"/>
  <observer kind="periodic" connection="GoalMeasurement" period-ms="400"/>
  <observer kind="periodic" connection="WorldState" period-ms="400"/>
  <observer kind="calls" connection="DriveCommand" period-ms="400"/>
  <observer kind="calls" connection="Action" period-ms="400"/>

  <observer kind="processes" component="CAN"/>
  <observer kind="processes" component="MO"/>
  <observer kind="processes" component="SO"/>
  <observer kind="processes" component="KI"/>
  <observer kind="processes" component="LASER"/>
  <observer kind="processes" component="OT"/>
  <observer kind="processes" component="ME"/>
  <observer kind="processes" component="GL"/>
  <observer kind="processes" component="WM"/>
  <observer kind="processes" component="BE"/>
  <observer kind="processes" component="PL"/>

  <observer kind="value" atom="drive_command(m)" connection="MotionDelta" field="command"
            magnitude="true" threshold="0.05" hysteresis="0.02" stale-ms="1000" debounce="3"/>
  <observer kind="value" atom="obs_wheels(w)" connection="MotionDelta" field="wheels"
            magnitude="true" threshold="0.05" hysteresis="0.02" stale-ms="1000" debounce="3"/>
  <observer kind="value" atom="obs_move(v)" connection="VisualMotion" field="speed"
            threshold="0.08" hysteresis="0.03" stale-ms="1000" debounce="3"/>
  <observer kind="value" atom="obs_obstacle(l)" connection="LaserScan" field="min_front"
            when="below" threshold="0.5" hysteresis="0.05" stale-ms="1000" debounce="3"/>

  <!-- ============ repair policy (docs/repair.md) ============ -->
  <!-- Ten repairs of the stack within ten minutes: the scripted run of mbd demo makes four, and
       a start that is slow on a loaded machine and retried counts too; thirty seconds to
       become ready for the same reason. -->
  <repair>
    <budget restarts="10" within-s="600"/>
    <budget component="CAN" restarts="3" within-s="120"/>
    <stop timeout-s="2"/>
    <start ready-timeout-s="30"/>
    <safe-action kind="stop" components="PL BE MO"/>
    <!-- hardware repair (seed Section 7.2): a hung encoder circuit is reset through MO;
         a dead motor cannot be repaired here: the robot is brought to a safe stop -->
    <action type="encoder" name="reset-encoders" kind="query" key="robot/motion/reset_encoders" timeout-s="3"/>
    <action type="motor" name="safe-stop" kind="safe-stop"/>
  </repair>

  <!-- ============ how the launcher runs each service (mbd/repair/launch.py) ============ -->
  <launch component="CAN" command="python -m mbd.robot.services.can" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="MO" command="python -m mbd.robot.services.mo" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="SO" command="python -m mbd.robot.services.so" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="KI" command="python -m mbd.robot.services.ki" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="LASER" command="python -m mbd.robot.services.laser" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="OT" command="python -m mbd.robot.services.ot" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="ME" command="python -m mbd.robot.services.me" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="GL" command="python -m mbd.robot.services.gl" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="WM" command="python -m mbd.robot.services.wm" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="BE" command="python -m mbd.robot.services.be" stop-timeout-s="2" ready-timeout-s="30"/>
  <launch component="PL" command="python -m mbd.robot.services.pl" stop-timeout-s="2" ready-timeout-s="30"/>
</model>
