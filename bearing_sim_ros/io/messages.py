"""The rig's messages as plain field dicts: one source for the node and the recorder.

``MessageStream`` turns each simulated block (and the session's ground truth)
into the list of messages the live node publishes: topic, ROS type, log time
and fields (nested dicts mirroring the ROS message, numpy arrays for the bulk
data). The node converts them to rclpy messages; the offline recorder
serialises them to CDR. Both therefore carry exactly the same content.

No ROS imports here.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from . import blocks
from ..physics.kinematics import frequency_ratios
from .topics import (BEARINGS, CLOCK, DIAGNOSTIC_ARRAY, FLOAT64_MULTI_ARRAY,  # noqa: F401
                     GLOBAL_TOPICS, GT_PERIOD, GT_RAMP_PERIOD, IMU, JOINT_STATE, MARKER_ARRAY,
                     OK, OPTIONAL_TOPICS, TF_MESSAGE, TOPICS, WARN, ERROR, OutMessage, stamp)

__all__ = ["OutMessage", "MessageStream", "TOPICS", "GLOBAL_TOPICS", "OPTIONAL_TOPICS",
           "FLOAT64_MULTI_ARRAY", "IMU", "JOINT_STATE", "DIAGNOSTIC_ARRAY", "CLOCK", "TF_MESSAGE",
           "MARKER_ARRAY", "stamp", "Decimator"]

class Decimator:
    """Anti-aliased decimation of a multi-channel stream, state carried between blocks.

    An 8th-order Butterworth low-pass at 0.4 x the output rate, then every
    M-th sample by global sample index, so the output never depends on
    block boundaries.
    """

    def __init__(self, sample_rate: int, out_rate: float, channels: int):
        from ..physics.designs import designed
        factor = sample_rate / out_rate
        if abs(factor - round(factor)) > 1e-9 * factor or round(factor) < 1:
            raise ValueError(f"imu_rate = {out_rate!r}: must divide sampling.rate = "
                             f"{sample_rate} Hz into a whole decimation factor")
        self.factor = int(round(factor))
        self.out_rate = float(out_rate)
        # scipy's designs, kept on disk (designs.py): a node need not import scipy.signal.
        args = (float(out_rate), float(sample_rate))

        def lowpass():
            from scipy import signal  # lazily: only a miss of the design cache pays
            return signal.butter(8, 0.4 * out_rate, fs=sample_rate, output="sos")

        def noise_gain():
            from scipy import signal
            impulse = signal.sosfilt(self.sos, np.r_[1.0, np.zeros(20 * self.factor + 2000)])
            return [np.sum(impulse ** 2)]

        self.sos = designed("imu_lowpass", args, lowpass, (4, 6)).copy()
        self.zi = np.zeros((self.sos.shape[0], 2, channels))
        #: Variance gain for white noise through the filter (sum of h^2).
        self.noise_gain = float(designed("imu_noise_gain", args, noise_gain, (1,))[0])

    def process(self, start: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(global sample indices kept, filtered values there) for samples from ``start``."""
        from ..physics.filters import sosfilt_block  # lazily: numba loads with the kernel, not here
        y = sosfilt_block(self.sos, x, self.zi)          # self.zi carries on in place
        first = (-start) % self.factor
        return start + np.arange(first, x.shape[0], self.factor), y[first::self.factor]


class MessageStream:
    """Blocks and ground truth in, the rig's messages out.

    Args:
        config: the rig's Config (geometry, sampling, sensor, imu_rate, publish_clock).
        hardware_id: ``hardware_id`` of the diagnostic statuses (the node's name).
    """

    def __init__(self, config, hardware_id: str = "bearing_sim"):
        self.config = config
        self.hardware_id = hardware_id
        self.publish_clock = config.rig.publish_clock
        b = config.bearing
        self._ratios = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                        b.contact_angle)
        self._decimator: Decimator | None = None
        self.set_imu_rate(config.rig.imu_rate)
        from .scene import MarkerStream
        self.markers = MarkerStream(config, config.rig.markers)
        self._gt_signature = None
        self._gt_last = -math.inf

    # -- settings ----------------------------------------------------------------------

    def set_imu_rate(self, rate: float) -> None:
        """Change the Imu rate (Hz, 0 = off); filters restart."""
        self.imu_rate = float(rate)
        # One filter for both bearings' x and y (each channel is filtered on its own).
        self._decimator = (None if rate == 0 else
                           Decimator(self.config.sampling.rate, rate, 2 * len(BEARINGS)))

    def set_markers(self, on: bool) -> None:
        """Turn ``~/markers`` on or off (off sends one DELETEALL)."""
        self.markers.set_enabled(on)

    def set_sensor(self, sensor) -> None:
        """Use new sensor parameters for the Imu covariance."""
        self.config = _replace_sensor(self.config, sensor)

    # -- messages ----------------------------------------------------------------------

    def block_messages(self, block, truth, dropped: int = 0) -> list[OutMessage]:
        """Every message of one block, in publication order."""
        t_end = block.t0 + block.n / block.sample_rate
        out = []
        if self.publish_clock:
            out.append(OutMessage("/clock", CLOCK, t_end, {"clock": stamp(t_end)}))
        for b in BEARINGS:
            for kind in ("accel", "velocity", "displacement"):
                fields = blocks.encode(block.t0, block.sample_rate, block.seq, dropped,
                                       block.channels[f"{b}/{kind}"])
                out.append(OutMessage(f"{b}/{kind}", FLOAT64_MULTI_ARRAY, t_end, fields))
        dec = self._decimator
        if dec is not None:
            idx, values = dec.process(block.start, np.concatenate(
                [block.channels[f"{b}/accel"] for b in BEARINGS], axis=1))
            per_bearing = values.reshape(len(idx), len(BEARINGS), 2)     # sample, bearing, x/y
            for k, b in enumerate(BEARINGS):
                out.extend(self._imu(b, i / block.sample_rate, v, dec, t_end)
                           for i, v in zip(idx, per_bearing[:, k]))
        out.append(OutMessage("shaft/joint_state", JOINT_STATE, t_end, {
            "header": {"stamp": stamp(block.t0), "frame_id": ""},
            "name": ["shaft"],
            "position": [float(block.channels["shaft/angle"][0])],
            "velocity": [float(block.channels["shaft/speed"][0])],
            "effort": [],
        }))
        gt = self._maybe_ground_truth(truth, t_end)
        if gt is not None:
            out.append(gt)
        out.extend(self.markers.messages(block, truth))
        return out

    def _imu(self, bearing, t, accel, dec, log_time) -> OutMessage:
        s = self.config.sensor
        var = s.noise_stddev ** 2 * dec.noise_gain + s.dynamic_bias_stddev ** 2
        cov = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 0.0]
        g = self.config.rotor.gravity
        # REP 145: the accelerometer reports specific force, gravity included (+g up, +y).
        return OutMessage(f"{bearing}/imu", IMU, log_time, {
            "header": {"stamp": stamp(t), "frame_id": f"{bearing}_bearing"},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            "orientation_covariance": [-1.0] + [0.0] * 8,      # no orientation estimate
            "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
            "angular_velocity_covariance": [-1.0] + [0.0] * 8,  # no gyroscope
            "linear_acceleration": {"x": float(accel[0]), "y": float(accel[1]) + g, "z": 0.0},
            "linear_acceleration_covariance": cov,
        })

    def _maybe_ground_truth(self, truth, t_end) -> OutMessage | None:
        # A new fault, a cleared one or a new set-point goes out at once; a changing speed
        # or a growing defect every GT_RAMP_PERIOD; a steady state every GT_PERIOD.
        signature = (tuple((f.defect.kind, f.defect.bearing, f.defect.ball_index, f.onset,
                            f.defect.start_angle) for f in truth.faults), truth.target_speed)
        changing = truth.speed != truth.target_speed or bool(truth.growing)
        due = GT_RAMP_PERIOD if changing else GT_PERIOD
        if signature == self._gt_signature and truth.time - self._gt_last < due - 1e-9:
            return None
        self._gt_signature = signature
        self._gt_last = truth.time
        return self.ground_truth_message(truth, t_end)

    def ground_truth_message(self, truth, log_time: float | None = None) -> OutMessage:
        """The ``~/ground_truth`` DiagnosticArray for a GroundTruth."""
        f = truth.frequencies
        values = {
            "time_s": truth.time, "speed_rad_s": truth.speed,
            "target_speed_rad_s": truth.target_speed,
            "f_r_hz": f.shaft, "ftf_hz": f.ftf, "bpfo_hz": f.bpfo, "bpfi_hz": f.bpfi,
            "bsf_hz": f.bsf, "two_bsf_hz": f.two_bsf, "fault_count": len(truth.faults),
            "health": truth.health,
        }
        first = truth.faults[0] if truth.faults else None
        values.update({
            "fault.type": first.defect.kind if first else "none",
            "fault.bearing": first.defect.bearing if first else "",
            "fault.diameter_m": first.defect.diameter if first else 0.0,
            "fault.depth_m": first.defect.depth if first else 0.0,
            "fault.onset_s": first.onset if first else -1.0,
        })
        if truth.faults:
            summary = "; ".join(f"{x.defect.kind} fault on {x.defect.bearing} bearing, "
                                f"{x.defect.diameter * 1e3:.3f} mm since {x.onset:.3f} s"
                                for x in truth.faults)
        else:
            summary = "healthy"
        if truth.growing:
            summary += " (growing)"
        statuses = [_status(WARN if truth.faults else OK, f"{self.hardware_id}: ground truth",
                            summary, self.hardware_id, values)]
        line_of = {"inner": ("BPFI", f.bpfi), "outer": ("BPFO", f.bpfo),
                   "ball": ("2xBSF", f.two_bsf)}
        for i, x in enumerate(truth.faults):
            d = x.defect
            name, hz = line_of[d.kind]
            statuses.append(_status(WARN, f"{self.hardware_id}: fault {i}",
                                    f"{d.kind} fault on {d.bearing} bearing", self.hardware_id, {
                "type": d.kind, "bearing": d.bearing, "diameter_m": d.diameter,
                "depth_m": d.depth, "onset_s": x.onset, "angle_mode": d.angle_mode,
                "ball_index": d.ball_index if d.kind == "ball" else -1,
                "start_angle_rad": d.start_angle,
                "load_zone_fraction": round(x.load_fraction, 6), "loaded": x.loaded,
                "expected_line": name, "expected_line_hz": hz,
                "growing": (d.kind, d.bearing, d.ball_index if d.kind == "ball" else None)
                in truth.growing,
            }))
        t = truth.time if log_time is None else log_time
        return OutMessage("ground_truth", DIAGNOSTIC_ARRAY, t, {
            "header": {"stamp": stamp(truth.time), "frame_id": ""}, "status": statuses})


def _fmt(value) -> str:
    """A diagnostic value as plain text: numbers (numpy's too) as Python writes them."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))       # np.float64's repr would be 'np.float64(...)'
    return str(value)


def _status(level: int, name: str, message: str, hardware_id: str, values: dict) -> dict:
    return {"level": level, "name": name, "message": message, "hardware_id": hardware_id,
            "values": [{"key": k, "value": _fmt(v)} for k, v in values.items()]}


def diagnostics(hardware_id: str, time: float, statuses: list[tuple]) -> OutMessage:
    """A ``/diagnostics`` message from (level, name, message, values) tuples."""
    return OutMessage("/diagnostics", DIAGNOSTIC_ARRAY, time, {
        "header": {"stamp": stamp(time), "frame_id": ""},
        "status": [_status(level, name, message, hardware_id, values)
                   for level, name, message, values in statuses]})


def _replace_sensor(config, sensor):
    import dataclasses
    return dataclasses.replace(config, sensor=sensor)
