"""The rig's topics and ROS types, and a message as the rig hands it out.

Names only, and :class:`OutMessage`: what ``messages`` (the per-block stream) and
``scene`` (frames and markers) both build on, so neither needs the other's module.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from . import blocks

__all__ = ["OutMessage", "TOPICS", "GLOBAL_TOPICS", "OPTIONAL_TOPICS", "FLOAT64_MULTI_ARRAY",
           "IMU", "JOINT_STATE", "DIAGNOSTIC_ARRAY", "CLOCK", "TF_MESSAGE", "MARKER_ARRAY",
           "BEARINGS", "stamp"]

FLOAT64_MULTI_ARRAY = blocks.TYPE
IMU = "sensor_msgs/msg/Imu"
JOINT_STATE = "sensor_msgs/msg/JointState"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
CLOCK = "rosgraph_msgs/msg/Clock"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"

BEARINGS = ("left", "right")
#: Private topics (relative to the node, ``~/``) and their types. Binding.
TOPICS = {
    **{f"{b}/{kind}": FLOAT64_MULTI_ARRAY for b in BEARINGS
       for kind in ("accel", "velocity", "displacement")},
    **{f"{b}/imu": IMU for b in BEARINGS},
    "shaft/joint_state": JOINT_STATE,
    "ground_truth": DIAGNOSTIC_ARRAY,
}
#: Global topics.
GLOBAL_TOPICS = {"/diagnostics": DIAGNOSTIC_ARRAY, "/clock": CLOCK}
#: Topics that carry messages only when a key turns them on (``markers``), or once
#: per recording file (``/tf_static``).
OPTIONAL_TOPICS = {"markers": MARKER_ARRAY, "/tf_static": TF_MESSAGE}

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR = 0, 1, 2

GT_PERIOD = 1.0        # s of simulation time between ground-truth messages at steady state
GT_RAMP_PERIOD = 0.1   # s between them while the speed is changing


def stamp(t: float) -> dict:
    """builtin_interfaces/Time fields of a time in seconds."""
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


@dataclass(frozen=True)
class OutMessage:
    """One message to publish or record."""

    topic: str     # relative to the node ("right/accel") or absolute ("/clock")
    type: str      # ROS type name, e.g. "std_msgs/msg/Float64MultiArray"
    time: float    # simulation time the message belongs to (s): its log time
    fields: dict

    @cached_property
    def cdr(self) -> bytes:
        """The serialized message, computed once for the publisher and every recorder."""
        from .cdr import encode
        return encode(self.type, self.fields)
