"""Pure physics: parameters, kinematics, defects, the model and its stepping kernel.

numpy, scipy and numba only: no rclpy, no I/O, no clock reads.
"""
