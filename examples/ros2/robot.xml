<?xml version="1.0" encoding="UTF-8"?>
<!-- A ROS 2 robot on rmw_zenoh: a talker and a listener, a laser and a follower that turns
     its scans into velocity commands.  Each component names the ROS 2 node it is, each
     connection the topic or service; the observers derive the Zenoh keys from them for the
     domain in force ($ROS_DOMAIN_ID, else 0).  docs/ros2.md walks through it. -->
<model name="ros2-robot" format="1">
  <component name="talker" ros-node="/talker">
    <output connection="chatter"/>
  </component>
  <component name="listener" ros-node="/listener">
    <output connection="count"/>
  </component>
  <component name="laser" ros-node="/laser">
    <output connection="scan"/>
  </component>
  <component name="follower" ros-node="/follower">
    <output connection="cmd_vel">
      <input connection="scan"/>
    </output>
  </component>

  <connection name="chatter" ros-topic="/chatter" ros-type="std_msgs/msg/String"/>
  <connection name="scan" ros-topic="/scan" ros-type="sensor_msgs/msg/LaserScan"/>
  <connection name="cmd_vel" ros-topic="/cmd_vel" ros-type="geometry_msgs/msg/Twist"/>
  <connection name="count" ros-service="/listener/get_count" ros-type="std_srvs/srv/Trigger"/>

  <dependency component="listener" on="talker" strength="weak"/>
  <dependency component="follower" on="laser" strength="weak"/>

  <!-- each node is present (its liveliness token) ... -->
  <observer kind="ros2-node" component="talker" grace-ms="3000"/>
  <observer kind="ros2-node" component="listener" grace-ms="3000"/>
  <observer kind="ros2-node" component="laser" grace-ms="3000"/>
  <observer kind="ros2-node" component="follower" grace-ms="3000"/>
  <!-- ... and does its work: topics at 10 Hz (a period with margin), the service answers -->
  <observer kind="ros2-topic" connection="chatter" period-ms="400" grace-ms="3000"/>
  <observer kind="ros2-topic" connection="scan" period-ms="400" grace-ms="3000"/>
  <observer kind="ros2-topic" connection="cmd_vel" period-ms="400" grace-ms="3000"/>
  <observer kind="ros2-service" connection="count" period-ms="300" timeout-ms="300" grace-ms="3000"/>

  <repair>
    <budget restarts="20" within-s="600"/>
    <stop timeout-s="2"/>
    <start ready-timeout-s="15"/>
  </repair>

  <launch component="talker" command="python nodes/ros2_node.py talker" cwd="." ready="alive:0.3"/>
  <launch component="listener" command="python nodes/ros2_node.py listener" cwd="." ready="alive:0.3"/>
  <launch component="laser" command="python nodes/ros2_node.py laser" cwd="." ready="alive:0.3"/>
  <launch component="follower" command="python nodes/ros2_node.py follower" cwd="." ready="alive:0.3"/>
</model>
