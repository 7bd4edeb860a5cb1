"""CDR (XCDR1, little endian) encoders for the rig's message types.

The generic serializer of mcap_ros2 walks every float in Python (about
0.75 ms for one 1,920-sample block), and rclpy's needs a ROS install. These
encoders write the bulk float64 data with one numpy ``tobytes``. Tests pin
their output byte for byte to rclpy's ``serialize_message`` and to
mcap_ros2's serializer.

>>> encode("rosgraph_msgs/msg/Clock", {"clock": {"sec": 1, "nanosec": 5}}).hex()
'000100000100000005000000'
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = ["encode", "ENCODERS"]

_HEADER = b"\x00\x01\x00\x00"   # CDR_LE encapsulation, options 0
_U32 = struct.Struct("<I")
_I32U32 = struct.Struct("<iI")
#: An Imu after its header: orientation (4), its covariance (9), angular velocity (3), its
#: covariance (9), linear acceleration (3), its covariance (9); each field 8-aligned, so
#: together one 8-aligned run of 37 doubles.
_IMU_BODY = struct.Struct("<37d")
_I32 = struct.Struct("<i")
_3I32 = struct.Struct("<3i")
_4F32 = struct.Struct("<4f")
_3D = struct.Struct("<3d")
_7D = struct.Struct("<7d")


class _Writer:
    """Append-only CDR buffer; alignment is relative to the end of the encapsulation header."""

    __slots__ = ("buf",)

    def __init__(self):
        self.buf = bytearray(_HEADER)

    def align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += b"\x00" * pad

    def u8(self, v: int) -> None:
        self.buf.append(v)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += _U32.pack(v)

    def time(self, t: dict) -> None:
        self.align(4)
        self.buf += _I32U32.pack(t["sec"], t["nanosec"])

    def string(self, s: str) -> None:
        data = s.encode("utf-8")
        self.u32(len(data) + 1)
        self.buf += data
        self.buf.append(0)

    def f64_fixed(self, st: struct.Struct, values) -> None:
        self.align(8)
        self.buf += st.pack(*values)

    def f64_seq(self, values) -> None:
        arr = np.ascontiguousarray(values, dtype="<f8")
        self.u32(arr.size)
        if arr.size:
            self.align(8)
            self.buf += arr.tobytes()

    def header(self, h: dict) -> None:
        self.time(h["stamp"])
        self.string(h["frame_id"])


def _float64_multi_array(f: dict, w: _Writer) -> None:
    dims = f["layout"]["dim"]
    w.u32(len(dims))
    for d in dims:
        w.string(d["label"])
        w.u32(d["size"])
        w.u32(d["stride"])
    w.u32(f["layout"]["data_offset"])
    w.f64_seq(f["data"])


def _imu(f: dict, w: _Writer) -> None:
    w.header(f["header"])
    o, av, la = f["orientation"], f["angular_velocity"], f["linear_acceleration"]
    oc, ac, lc = (f["orientation_covariance"], f["angular_velocity_covariance"],
                  f["linear_acceleration_covariance"])
    if not len(oc) == len(ac) == len(lc) == 9:
        raise ValueError(f"an Imu covariance has {len(oc)}, {len(ac)}, {len(lc)} elements, "
                         "not 9")
    w.f64_fixed(_IMU_BODY, (o["x"], o["y"], o["z"], o["w"], *oc, av["x"], av["y"], av["z"], *ac,
                            la["x"], la["y"], la["z"], *lc))


def _joint_state(f: dict, w: _Writer) -> None:
    w.header(f["header"])
    w.u32(len(f["name"]))
    for name in f["name"]:
        w.string(name)
    w.f64_seq(f["position"])
    w.f64_seq(f["velocity"])
    w.f64_seq(f["effort"])


def _diagnostic_array(f: dict, w: _Writer) -> None:
    w.header(f["header"])
    w.u32(len(f["status"]))
    for s in f["status"]:
        w.u8(s["level"])
        w.string(s["name"])
        w.string(s["message"])
        w.string(s["hardware_id"])
        w.u32(len(s["values"]))
        for kv in s["values"]:
            w.string(kv["key"])
            w.string(kv["value"])


def _clock(f: dict, w: _Writer) -> None:
    w.time(f["clock"])


def _tf_message(f: dict, w: _Writer) -> None:
    w.u32(len(f["transforms"]))
    for t in f["transforms"]:
        w.header(t["header"])
        w.string(t["child_frame_id"])
        tr, q = t["transform"]["translation"], t["transform"]["rotation"]
        w.f64_fixed(_7D, (tr["x"], tr["y"], tr["z"], q["x"], q["y"], q["z"], q["w"]))


def _bytes(w: _Writer, data: bytes) -> None:
    w.u32(len(data))
    w.buf += data


def _rgba(w: _Writer, c: dict) -> None:
    w.align(4)
    w.buf += _4F32.pack(c["r"], c["g"], c["b"], c["a"])


def _marker(m: dict, w: _Writer) -> None:
    w.header(m["header"])
    w.string(m["ns"])
    w.align(4)
    w.buf += _3I32.pack(m["id"], m["type"], m["action"])
    p, q, s = m["pose"]["position"], m["pose"]["orientation"], m["scale"]
    w.f64_fixed(_7D, (p["x"], p["y"], p["z"], q["x"], q["y"], q["z"], q["w"]))
    w.f64_fixed(_3D, (s["x"], s["y"], s["z"]))
    _rgba(w, m["color"])
    w.time(m["lifetime"])
    w.u8(bool(m["frame_locked"]))
    points = np.ascontiguousarray(m["points"], dtype="<f8").reshape(-1, 3)
    w.u32(len(points))
    if len(points):
        w.align(8)
        w.buf += points.tobytes()
    w.u32(len(m["colors"]))
    for c in m["colors"]:
        _rgba(w, c)
    w.string(m["texture_resource"])
    tex = m["texture"]
    w.header(tex["header"])
    w.string(tex["format"])
    _bytes(w, bytes(tex["data"]))
    w.u32(len(m["uv_coordinates"]))
    for uv in m["uv_coordinates"]:
        w.buf += struct.pack("<2f", uv["u"], uv["v"])
    w.string(m["text"])
    w.string(m["mesh_resource"])
    w.string(m["mesh_file"]["filename"])
    _bytes(w, bytes(m["mesh_file"]["data"]))
    w.u8(bool(m["mesh_use_embedded_materials"]))


def _marker_array(f: dict, w: _Writer) -> None:
    w.u32(len(f["markers"]))
    for m in f["markers"]:
        _marker(m, w)


ENCODERS = {
    "std_msgs/msg/Float64MultiArray": _float64_multi_array,
    "sensor_msgs/msg/Imu": _imu,
    "sensor_msgs/msg/JointState": _joint_state,
    "diagnostic_msgs/msg/DiagnosticArray": _diagnostic_array,
    "rosgraph_msgs/msg/Clock": _clock,
    "tf2_msgs/msg/TFMessage": _tf_message,
    "visualization_msgs/msg/MarkerArray": _marker_array,
}


def encode(type_name: str, fields: dict) -> bytes:
    """CDR bytes of a message given as ``io.messages`` field dicts."""
    w = _Writer()
    ENCODERS[type_name](fields, w)
    return bytes(w.buf)
