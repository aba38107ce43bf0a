"""ROS 2 on rmw_zenoh without ROS installed: the graph, observers, repair, /diagnostics.

Nothing of ``mbd`` imports this package; it plugs in through entry points
(``mbd.commands``, ``mbd.observers``).  The wire facts are rmw_zenoh's
(:mod:`mbd.observers.ros2.names`, :mod:`mbd.observers.ros2.wire`).
"""
