"""ROS 2 Jazzy type facts the recorder needs without a ROS install.

For each message type the rig publishes: the ``ros2msg`` schema text (the
field definitions, dependencies after the 80-``=`` delimiter, as rosbag2
concatenates them) and the RIHS01 type-description hash rosbag2 stores in
metadata.yaml. A test checks both against the installed Jazzy interfaces.
"""

from __future__ import annotations

import yaml

__all__ = ["SCHEMAS", "TYPE_HASHES", "schema_text", "qos_profiles", "QOS_YAML"]

_DELIM = "=" * 80

_DEFS = {
    "std_msgs/msg/Float64MultiArray": "MultiArrayLayout layout\nfloat64[] data\n",
    "std_msgs/msg/MultiArrayLayout": "MultiArrayDimension[] dim\nuint32 data_offset\n",
    "std_msgs/msg/MultiArrayDimension": "string label\nuint32 size\nuint32 stride\n",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "sensor_msgs/msg/Imu": (
        "std_msgs/Header header\n"
        "geometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
        "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
        "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n"),
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"),
    "diagnostic_msgs/msg/DiagnosticArray": "std_msgs/Header header\nDiagnosticStatus[] status\n",
    "diagnostic_msgs/msg/DiagnosticStatus": (
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n"
        "string message\nstring hardware_id\nKeyValue[] values\n"),
    "diagnostic_msgs/msg/KeyValue": "string key\nstring value\n",
    "rosgraph_msgs/msg/Clock": "builtin_interfaces/Time clock\n",
}

_DEPS = {
    "std_msgs/msg/Float64MultiArray": ["std_msgs/msg/MultiArrayLayout",
                                       "std_msgs/msg/MultiArrayDimension"],
    "sensor_msgs/msg/Imu": ["std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                            "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Vector3"],
    "sensor_msgs/msg/JointState": ["std_msgs/msg/Header", "builtin_interfaces/msg/Time"],
    "diagnostic_msgs/msg/DiagnosticArray": ["std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                                            "diagnostic_msgs/msg/DiagnosticStatus",
                                            "diagnostic_msgs/msg/KeyValue"],
    "rosgraph_msgs/msg/Clock": ["builtin_interfaces/msg/Time"],
}

#: RIHS01 hashes of ROS 2 Jazzy (from the interfaces' type-description JSON).
TYPE_HASHES = {
    "std_msgs/msg/Float64MultiArray":
        "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
    "sensor_msgs/msg/Imu":
        "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    "sensor_msgs/msg/JointState":
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    "diagnostic_msgs/msg/DiagnosticArray":
        "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
    "rosgraph_msgs/msg/Clock":
        "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
}


def schema_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name``."""
    parts = [_DEFS[type_name]]
    for dep in _DEPS.get(type_name, []):
        parts.append(f"{_DELIM}\nMSG: {dep}\n{_DEFS[dep]}")
    return "".join(parts)


SCHEMAS = {name: schema_text(name) for name in TYPE_HASHES}

_INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_profiles(depth: int = 10) -> list[dict]:
    """The publishers' offered QoS in rosbag2 metadata v9 form (reliable, KeepLast)."""
    return [{
        "history": "keep_last", "depth": depth, "reliability": "reliable",
        "durability": "volatile", "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
        "liveliness": "automatic", "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }]


#: The same, as the YAML string stored in each MCAP channel's metadata.
QOS_YAML = yaml.safe_dump(qos_profiles(), sort_keys=False)
