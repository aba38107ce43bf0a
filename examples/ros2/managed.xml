<?xml version="1.0" encoding="UTF-8"?>
<!-- A managed (lifecycle) laser, brought up by the robot's own launch, and a follower the
     supervisor launches.  When the laser stops publishing while its node is still there
     (deactivated, or stuck in a transition), the repair is its lifecycle: deactivate,
     cleanup, configure, activate, through `mbd ros2 lifecycle` (docs/ros2.md). -->
<model name="ros2-managed" format="1">
  <component name="laser" ros-node="/laser">
    <output connection="scan"/>
  </component>
  <component name="follower" ros-node="/follower">
    <output connection="cmd_vel">
      <input connection="scan"/>
    </output>
  </component>

  <connection name="scan" ros-topic="/scan" ros-type="sensor_msgs/msg/LaserScan"/>
  <connection name="cmd_vel" ros-topic="/cmd_vel" ros-type="geometry_msgs/msg/Twist"/>

  <dependency component="follower" on="laser" strength="weak"/>

  <observer kind="ros2-node" component="laser" grace-ms="3000"/>
  <observer kind="ros2-node" component="follower" grace-ms="3000"/>
  <observer kind="ros2-topic" connection="scan" period-ms="400" grace-ms="3000"/>
  <observer kind="ros2-topic" connection="cmd_vel" period-ms="400" grace-ms="3000"/>

  <repair>
    <budget restarts="20" within-s="600"/>
    <stop timeout-s="2"/>
    <start ready-timeout-s="15"/>
    <!-- the router: $MBD_ROS2_ROUTER, else tcp/127.0.0.1:7447 -->
    <action component="laser" name="lifecycle-restart" kind="command" command="mbd ros2 lifecycle /laser restart" timeout-s="10"/>
  </repair>

  <launch component="follower" command="python nodes/ros2_node.py follower" cwd="." ready="alive:0.3"/>
</model>
