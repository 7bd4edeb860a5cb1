"""Room ``ros``: ROS 2 glue, the only room that imports rclpy and the *_msgs packages.

The rig nodes (``node``, ``managed``, sharing ``core``), the replay and detector
nodes, parameters, conversions, the dashboard's lifecycle, process lifecycle and
signals, and ``fleet`` (what ``launch/fleet.launch.py`` starts; no rclpy).

May import: every room below it (``physics``, ``dsp``, ``io``, ``rig``, ``datasets``,
``diagnosis``). Importing this package itself imports no rclpy.
"""
