"""``envelope_detector``: the reference diagnosis node that closes the loop.

    ros2 run bearing_sim_ros envelope_detector --ros-args -p rig:=/bearing_sim

It subscribes to ``<rig>/<b>/accel`` (SensorDataQoS) and ``<rig>/shaft/joint_state``,
runs :class:`bearing_sim_ros.diagnosis.detector.EnvelopeDetector` over a sliding window
for each bearing, and publishes its verdict (no fault, outer, inner or ball,
with confidence and line SNRs) on ``~/diagnosis``. It evaluates every ``hop``
seconds of *data*, not of wall time, so it works unchanged in real time, flat
out, or on a replayed bag. The bearing geometry comes from parameters or,
with ``geometry_source:=ground_truth``, from the rig's ``~/ground_truth``.
"""

from __future__ import annotations

import sys
from collections import deque

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..diagnosis.detector import EnvelopeDetector
from ..io import messages
from ..io.blocks import BlockFormatError, decode_cdr
from ..physics.kinematics import Frequencies, frequency_ratios
from .convert import diagnostic_values, to_msg
from .lifecycle import (construct, context_down, finished, init, spin_until_shutdown,
                        watch_teardown)

__all__ = ["EnvelopeDetectorNode", "main"]

LABEL = {"none": "no fault", "outer": "outer-race fault", "inner": "inner-race fault",
         "ball": "ball fault"}
AXES = {"x": 0, "y": 1}


class EnvelopeDetectorNode(Node):
    """Diagnoses the rig's bearings from their accelerometer blocks."""

    def __init__(self, **kwargs):
        super().__init__("envelope_detector", **kwargs)
        p = self.declare_parameter
        d = ParameterDescriptor
        self.rig = p("rig", "/bearing_sim", d(description="the rig node's name; topics "
                     "<rig>/<b>/accel, <rig>/shaft/joint_state")).value.rstrip("/")
        self.bearings = list(p("bearings", ["right", "left"], d(
            description="bearings to watch")).value)
        self.axis = p("axis", "y", d(description="accelerometer axis: x or y (y = load "
                      "direction)")).value
        self.window = p("window", 1.0, d(description="analysed span [s]")).value
        self.hop = p("hop", 0.5, d(description="data between verdicts [s]")).value
        self.line_threshold = p("line_threshold", 12.0, d(
            description="mean line SNR of a fault family at or above which it is found [dB]"
        )).value
        self.outer_threshold = p("outer_threshold", 20.0, d(
            description="the same for the outer family, above a healthy bearing's "
                        "varying-compliance BPFO line [dB]")).value
        self.outer_min_sk = p("outer_min_sk", 2.0, d(
            description="spectral kurtosis the band needs for an outer-race verdict")).value
        self.min_band_rms = p("min_band_rms", 0.02, d(
            description="quietest band the kurtogram may choose [m/s^2]")).value
        self.geometry_source = p("geometry_source", "parameters", d(
            description="parameters or ground_truth")).value
        geo = [p(name, default, d(description=desc)).value for name, default, desc in (
            ("pitch_diameter", 0.052, "bearing pitch diameter D [m]"),
            ("ball_diameter", 0.0119, "ball diameter d [m]"),
            ("ball_count", 8, "number of balls"),
            ("contact_angle", 0.0, "contact angle [rad]"))]
        if self.axis not in AXES:
            raise ValueError(f"axis = {self.axis!r}: one of x, y")
        for b in self.bearings:
            if b not in ("left", "right"):
                raise ValueError(f"bearings: {b!r}: each one of left, right")
        if self.geometry_source not in ("parameters", "ground_truth"):
            raise ValueError(f"geometry_source = {self.geometry_source!r}: parameters or "
                             "ground_truth")
        if not (0 < self.hop and 0.1 <= self.window <= 60):
            raise ValueError("window must be in [0.1, 60] s and hop > 0")
        self.ratios: Frequencies | None = (frequency_ratios(*geo)
                                           if self.geometry_source == "parameters" else None)
        self.detectors: dict[str, EnvelopeDetector] = {}
        self.last_eval: dict[str, float] = {}
        self.verdicts: dict[str, object] = {}
        self._joint: deque = deque(maxlen=400)        # (t, angle, speed)
        self._last_seq: dict[str, int] = {}
        self.gaps = 0

        for b in self.bearings:
            # Raw CDR: the samples become a numpy view, no message object is built.
            self.create_subscription(Float64MultiArray, f"{self.rig}/{b}/accel",
                                     lambda m, b=b: self._on_block(b, m),
                                     qos_profile_sensor_data, raw=True)
        self.create_subscription(JointState, f"{self.rig}/shaft/joint_state", self._on_joint,
                                 qos_profile_sensor_data)
        if self.geometry_source == "ground_truth":
            self.create_subscription(DiagnosticArray, f"{self.rig}/ground_truth",
                                     self._on_truth, 10)
        reliable = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST, depth=10)
        self.pub = self.create_publisher(DiagnosticArray, "~/diagnosis", reliable)
        self.get_logger().info(
            f"watching {', '.join(self.bearings)} of {self.rig} ({self.axis} axis), window "
            f"{self.window:g} s every {self.hop:g} s; geometry from {self.geometry_source}")

    # -- inputs -------------------------------------------------------------------------

    def _on_joint(self, msg: JointState) -> None:
        if msg.position and msg.velocity:
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            self._joint.append((t, msg.position[0], msg.velocity[0]))

    def _on_truth(self, msg: DiagnosticArray) -> None:
        v = diagnostic_values(msg.status[0])
        try:
            f_r = float(v["f_r_hz"])
            if f_r > 0:
                self.ratios = Frequencies(1.0, float(v["ftf_hz"]) / f_r,
                                          float(v["bpfo_hz"]) / f_r, float(v["bpfi_hz"]) / f_r,
                                          float(v["bsf_hz"]) / f_r)
                for det in self.detectors.values():
                    det.set_ratios(self.ratios)
        except (KeyError, ValueError):
            pass

    def _shaft_at(self, t: float):
        """(angle, speed) at time t from the latest joint state not after it."""
        best = None
        for tj, angle, speed in reversed(self._joint):
            if tj <= t + 1e-9:
                best = (tj, angle, speed)
                break
        if best is None:
            return None
        tj, angle, speed = best
        return angle + speed * (t - tj), speed

    def _on_block(self, bearing: str, msg) -> None:
        try:
            block = decode_cdr(msg)
        except BlockFormatError as exc:
            self.get_logger().warning(f"{bearing}: {exc}", throttle_duration_sec=10.0)
            return
        last = self._last_seq.get(bearing)
        if last is not None and block.seq != last + 1:
            self.gaps += 1
            self.get_logger().warning(f"{bearing}: block {last + 1} missing (got {block.seq}); "
                                      "the window restarts", throttle_duration_sec=5.0)
        self._last_seq[bearing] = block.seq
        if self.ratios is None:
            return                                        # waiting for the ground truth
        shaft = self._shaft_at(block.t0)
        if shaft is None:
            return                                        # no joint state yet
        det = self.detectors.get(bearing)
        if det is None or det.fs != block.sample_rate:
            det = self.detectors[bearing] = EnvelopeDetector(
                self.ratios, block.sample_rate, window=self.window,
                line_threshold=self.line_threshold, outer_threshold=self.outer_threshold,
                outer_min_sk=self.outer_min_sk, min_band_rms=self.min_band_rms)
        det.push(block.t0, block.samples[:, AXES[self.axis]], *shaft)
        t_end = block.t_end
        if det.ready and t_end - self.last_eval.get(bearing, -1e9) >= self.hop - 1e-9:
            self.last_eval[bearing] = t_end
            self._publish(bearing, det.evaluate())

    # -- output -------------------------------------------------------------------------

    def _publish(self, bearing: str, verdict) -> None:
        if verdict is None:
            return
        before = self.verdicts.get(bearing)
        self.verdicts[bearing] = verdict
        if before is None or before.kind != verdict.kind:
            self.get_logger().info(f"{bearing} bearing: {LABEL[verdict.kind]} (confidence "
                                   f"{verdict.confidence:.2f}, band {verdict.band[0]:.0f}-"
                                   f"{verdict.band[1]:.0f} Hz, spectral kurtosis "
                                   f"{verdict.spectral_kurtosis:.1f}) at t = {verdict.t_end:.2f} s")
        values = {"verdict": verdict.kind, "confidence": round(verdict.confidence, 4),
                  "kurtosis": round(verdict.kurtosis, 3), "speed_rad_s": verdict.speed,
                  "window_start_s": verdict.t_start, "window_end_s": verdict.t_end,
                  "order_normalised": verdict.order_normalised,
                  "band_lo_hz": round(verdict.band[0], 1), "band_hi_hz": round(verdict.band[1], 1),
                  "spectral_kurtosis": round(verdict.spectral_kurtosis, 3)}
        values.update({f"score_{k}": round(v, 5) for k, v in verdict.scores.items()})
        values.update({f"snr_{k}_db": round(v, 2) for k, v in verdict.snr.items()})
        level = messages.WARN if verdict.faulty else messages.OK
        out = messages.diagnostics(self.rig, verdict.t_end, [
            (level, f"{self.get_name()}: {bearing} bearing",
             f"{LABEL[verdict.kind]} (confidence {verdict.confidence:.2f})", values)])
        try:
            self.pub.publish(to_msg(out))
        except Exception:  # noqa: BLE001
            if not context_down(self):
                raise


def main(args=None) -> int:
    """Console script ``envelope_detector``."""
    try:
        init("envelope_detector", args)
        node = construct(EnvelopeDetectorNode)
    except (ValueError, TypeError) as exc:
        print(f"envelope_detector: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    if node is None:                  # stopped while starting
        rclpy.try_shutdown()
        finished()
        return 0
    try:
        spin_until_shutdown(node)
    finally:
        watch_teardown()
        node.destroy_node()
        rclpy.try_shutdown()
        finished()
    return 0


if __name__ == "__main__":
    sys.exit(main())
