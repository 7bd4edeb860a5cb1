"""Field dicts of ``io.messages`` -> rclpy messages (and back, for consumers)."""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension
from visualization_msgs.msg import MarkerArray

from ..io import messages as m

__all__ = ["to_msg", "MSG_CLASSES"]

MSG_CLASSES = {
    m.FLOAT64_MULTI_ARRAY: Float64MultiArray,
    m.IMU: Imu,
    m.JOINT_STATE: JointState,
    m.DIAGNOSTIC_ARRAY: DiagnosticArray,
    m.CLOCK: Clock,
    m.MARKER_ARRAY: MarkerArray,
}
try:                    # every ROS install has tf2_msgs; the PyPI wheels do not
    from tf2_msgs.msg import TFMessage
    MSG_CLASSES[m.TF_MESSAGE] = TFMessage
except ImportError:
    pass


def _time(f) -> Time:
    return Time(sec=f["sec"], nanosec=f["nanosec"])


def _header(f) -> Header:
    return Header(stamp=_time(f["stamp"]), frame_id=f["frame_id"])


def _float64_multi_array(f) -> Float64MultiArray:
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d["label"], size=d["size"], stride=d["stride"])
                      for d in f["layout"]["dim"]]
    msg.layout.data_offset = f["layout"]["data_offset"]
    # array('d', bytes) is ~100x faster than assigning the ndarray (environment.md).
    msg.data = array.array("d", np.ascontiguousarray(f["data"], dtype=np.float64).tobytes())
    return msg


def _imu(f) -> Imu:
    msg = Imu()
    msg.header = _header(f["header"])
    o, w, a = f["orientation"], f["angular_velocity"], f["linear_acceleration"]
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        o["x"], o["y"], o["z"], o["w"])
    msg.orientation_covariance = f["orientation_covariance"]
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
        w["x"], w["y"], w["z"])
    msg.angular_velocity_covariance = f["angular_velocity_covariance"]
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
        a["x"], a["y"], a["z"])
    msg.linear_acceleration_covariance = f["linear_acceleration_covariance"]
    return msg


def _joint_state(f) -> JointState:
    return JointState(header=_header(f["header"]), name=f["name"], position=f["position"],
                      velocity=f["velocity"], effort=f["effort"])


def _diagnostic_array(f) -> DiagnosticArray:
    return DiagnosticArray(header=_header(f["header"]), status=[
        DiagnosticStatus(level=bytes([s["level"]]), name=s["name"], message=s["message"],
                         hardware_id=s["hardware_id"],
                         values=[KeyValue(key=v["key"], value=v["value"]) for v in s["values"]])
        for s in f["status"]])


def _clock(f) -> Clock:
    return Clock(clock=_time(f["clock"]))


_CONVERTERS = {
    m.FLOAT64_MULTI_ARRAY: _float64_multi_array,
    m.IMU: _imu,
    m.JOINT_STATE: _joint_state,
    m.DIAGNOSTIC_ARRAY: _diagnostic_array,
    m.CLOCK: _clock,
}


def to_msg(out: m.OutMessage):
    """The rclpy message for one ``OutMessage``."""
    return _CONVERTERS[out.type](out.fields)


def diagnostic_values(status) -> dict[str, str]:
    """key -> value of a DiagnosticStatus."""
    return {kv.key: kv.value for kv in status.values}
