"""ROS 2 Jazzy type facts the recorder needs without a ROS install.

For each message type the rig publishes: the ``ros2msg`` schema text (the
field definitions, dependencies after the 80-``=`` delimiter, as rosbag2
concatenates them) and the RIHS01 type-description hash rosbag2 stores in
metadata.yaml. A test checks both against the installed Jazzy interfaces.
"""

from __future__ import annotations

import yaml

__all__ = ["SCHEMAS", "TYPE_HASHES", "schema_text", "qos_profiles", "QOS_YAML",
           "TRANSIENT_LOCAL_TOPICS", "qos_yaml"]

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
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "geometry_msgs/msg/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"),
    "geometry_msgs/msg/Transform": (
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"),
    "visualization_msgs/msg/MarkerArray": "Marker[] markers\n",
    "visualization_msgs/msg/Marker": (
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n"
        "int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\n"
        "int32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\n"
        "int32 ARROW_STRIP=12\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n"
        "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n"
        "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n"
        "builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n"
        "std_msgs/ColorRGBA[] colors\nstring texture_resource\n"
        "sensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\n"
        "string mesh_resource\nMeshFile mesh_file\nbool mesh_use_embedded_materials\n"),
    "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "std_msgs/msg/ColorRGBA": "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    "builtin_interfaces/msg/Duration": "int32 sec\nuint32 nanosec\n",
    "sensor_msgs/msg/CompressedImage": (
        "std_msgs/Header header\nstring format\nuint8[] data\n"),
    "visualization_msgs/msg/UVCoordinate": "float32 u\nfloat32 v\n",
    "visualization_msgs/msg/MeshFile": "string filename\nuint8[] data\n",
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
    "tf2_msgs/msg/TFMessage": ["geometry_msgs/msg/TransformStamped", "std_msgs/msg/Header",
                               "builtin_interfaces/msg/Time", "geometry_msgs/msg/Transform",
                               "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion"],
    "visualization_msgs/msg/MarkerArray": [
        "visualization_msgs/msg/Marker", "std_msgs/msg/Header", "builtin_interfaces/msg/Time",
        "geometry_msgs/msg/Pose", "geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/Vector3", "std_msgs/msg/ColorRGBA", "builtin_interfaces/msg/Duration",
        "sensor_msgs/msg/CompressedImage", "visualization_msgs/msg/UVCoordinate",
        "visualization_msgs/msg/MeshFile"],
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
    # Not in the PyPI wheels; the test checks it against rosbags' Jazzy type store.
    "tf2_msgs/msg/TFMessage":
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "visualization_msgs/msg/MarkerArray":
        "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
}


def schema_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name``."""
    parts = [_DEFS[type_name]]
    for dep in _DEPS.get(type_name, []):
        parts.append(f"{_DELIM}\nMSG: {dep}\n{_DEFS[dep]}")
    return "".join(parts)


SCHEMAS = {name: schema_text(name) for name in TYPE_HASHES}

_INFINITE = {"sec": 9223372036, "nsec": 854775807}


#: Topics latched as tf2 latches them (transient local, KeepLast(1)): ``ros2 bag play``
#: offers them so again, and a late subscriber still gets the frames.
TRANSIENT_LOCAL_TOPICS = frozenset({"/tf_static"})


def qos_profiles(depth: int = 10, transient_local: bool = False) -> list[dict]:
    """The publishers' offered QoS in rosbag2 metadata v9 form (reliable, KeepLast)."""
    return [{
        "history": "keep_last", "depth": 1 if transient_local else depth,
        "reliability": "reliable",
        "durability": "transient_local" if transient_local else "volatile", "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE),
        "liveliness": "automatic", "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }]


#: The same, as the YAML string stored in each MCAP channel's metadata.
QOS_YAML = yaml.safe_dump(qos_profiles(), sort_keys=False)
_LATCHED_YAML = yaml.safe_dump(qos_profiles(transient_local=True), sort_keys=False)


def qos_yaml(topic: str) -> str:
    """The offered QoS of ``topic`` as an MCAP channel stores it."""
    return _LATCHED_YAML if topic in TRANSIENT_LOCAL_TOPICS else QOS_YAML
