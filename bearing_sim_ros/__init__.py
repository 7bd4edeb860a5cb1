"""bearing_sim_ros: a virtual rolling-bearing test rig for ROS 2.

The core (``physics``, ``simulation``, ``io``, ``analysis``, ``config``) runs
without ROS; only ``bearing_sim_ros.ros`` imports rclpy.
"""

__version__ = "0.1.0"
