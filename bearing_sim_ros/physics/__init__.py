"""Room ``physics``: the rotor-bearing model and everything it is computed with.

Parameters (frozen dataclasses in SI units), kinematics, defects, the model and
its stepping kernel, the realism mechanisms (path, background, installation,
intermittency, drive), the sensor chain, the rig's geometry group, and the
kernel's build (``compiled``: numba on first use or the ahead-of-time twins;
``aot``: builds them).

May import: numpy, scipy, numba. No other room, no rclpy, no I/O but the
compiled-kernel and filter-design caches, no clock reads.
"""
