"""ROS 2 glue: the only package that imports rclpy and the *_msgs packages."""
