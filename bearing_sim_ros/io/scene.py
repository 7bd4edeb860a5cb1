"""The rig in 3D: its frames on ``/tf_static`` and its parts as markers on ``~/markers``.

Frames come from the ``geometry`` group (see :mod:`bearing_sim_ros.physics.geometry`
for the axes). The markers draw, in the bearings' and the disk's frames:

- ``shaft``: a cylinder through both bearings, and ``shaft_mark``, an arrow on
  the disk face that turns with the shaft angle;
- ``disk``: a cylinder, moved by the disk's displacement x ``orbit_scale``;
- ``<b>/outer_ring`` and ``<b>/inner_ring``: circles at the outer and inner race
  contact radii, ``(D + d) / 2`` and ``(D - d) / 2``. The inner ring moves with
  the journal's displacement x ``orbit_scale``;
- ``<b>/balls``: one sphere of diameter d per ball on the pitch circle, ball
  j at the cage angle ``phi_c + 2 pi j / N_b`` (the defective ball in red);
- ``<b>/orbit``: the journal's path over the last ``ORBIT_SECONDS``, about its
  mean over that span, x ``orbit_scale``;
- ``defect``: a red sphere per defect: on the inner race at ``phi + phi_d0``
  (it turns with the shaft), on the outer race at ``phi_d0``, or at the centre
  of the defective ball (its spin is not drawn).

Everything is taken at the last sample of the block that carries the markers.
They go out with each block that holds a sample index that is a multiple of
``sampling.rate / MARKER_RATE``: 5 times a second of simulation time, whatever
the block size.

No ROS imports here.
"""

from __future__ import annotations

import collections
import math

import numpy as np

from ..physics.geometry import FRAMES, RIG_FRAME, frame_poses
from .topics import BEARINGS, MARKER_ARRAY, TF_MESSAGE, OutMessage, stamp

__all__ = ["TF_MESSAGE", "MARKER_ARRAY", "MARKER_RATE", "ORBIT_SECONDS", "tf_static",
           "MarkerStream", "CYLINDER", "ARROW", "LINE_STRIP", "SPHERE", "SPHERE_LIST",
           "DELETEALL"]

MARKER_RATE = 5.0       # Hz, markers per second of simulation time
ORBIT_SECONDS = 0.2     # s of journal path drawn
ORBIT_POINT_RATE = 2000.0   # Hz, samples kept for the orbit lines
CIRCLE_POINTS = 72      # points of a ring's line strip

# visualization_msgs/Marker types and actions
ARROW, CYLINDER, SPHERE, LINE_STRIP, SPHERE_LIST = 0, 3, 2, 4, 7
ADD, DELETEALL = 0, 3

#: Sizes the markers draw with (m), beside the geometry's own: line widths, the
#: shaft's reach past the outermost part, the shaft mark, and a defect's least size.
RING_LINE = 2e-3            # width of the race circles
ORBIT_LINE = 1e-3           # width of the orbit lines
SHAFT_REACH = 1.0           # pitch diameters the shaft reaches past the outermost part
MARK_LENGTH = 0.45          # the shaft mark's length, in disk diameters
MARK_GAP = 1e-3             # the mark stands this far off the disk's face
MARK_SHAFT, MARK_HEAD = 0.01, 0.02     # arrow shaft and head diameters
DEFECT_MIN = 0.25           # a race defect is drawn at least this many ball diameters
BALL_DEFECT = 1.1           # a defective ball's marker, in ball diameters (around the ball)


def _hex(code: str) -> tuple:
    """(r, g, b, a) in 0..1 from ``#rrggbb`` (opaque)."""
    return tuple(int(code[k:k + 2], 16) / 255.0 for k in (1, 3, 5)) + (1.0,)


_STEEL, _DISK, _MARK = _hex("#9ea3ad"), _hex("#737885"), _hex("#f2bf1a")
_RING, _BALL, _RED, _ORBIT = _hex("#598cd9"), _hex("#d9d9e0"), _hex("#e61a1a"), _hex("#1abf4d")
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def tf_static(config, time: float = 0.0) -> OutMessage:
    """The ``/tf_static`` TFMessage: ``rig`` -> each bearing and the disk (log time ``time``)."""
    transforms = []
    for child, ((x, y, z), (qx, qy, qz, qw)) in frame_poses(config.geometry).items():
        transforms.append({
            "header": {"stamp": stamp(time), "frame_id": RIG_FRAME},
            "child_frame_id": child,
            "transform": {"translation": {"x": x, "y": y, "z": z},
                          "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}},
        })
    assert [t["child_frame_id"] for t in transforms] == list(FRAMES)
    return OutMessage("/tf_static", TF_MESSAGE, time, {"transforms": transforms})


def _marker(frame: str, t: float, ns: str, kind: int, *, position=(0.0, 0.0, 0.0),
            orientation=_IDENTITY, scale=(1.0, 1.0, 1.0), color=_STEEL, points=None,
            colors=(), action: int = ADD, marker_id: int = 0) -> dict:
    px, py, pz = position
    ox, oy, oz, ow = orientation
    return {
        "header": {"stamp": stamp(t), "frame_id": frame}, "ns": ns, "id": marker_id,
        "type": kind, "action": action,
        "pose": {"position": {"x": px, "y": py, "z": pz},
                 "orientation": {"x": ox, "y": oy, "z": oz, "w": ow}},
        "scale": {"x": scale[0], "y": scale[1], "z": scale[2]},
        "color": dict(zip("rgba", color)),
        "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False,
        "points": np.zeros((0, 3)) if points is None else np.asarray(points, dtype=float),
        "colors": [dict(zip("rgba", c)) for c in colors],
        "texture_resource": "",
        "texture": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                    "format": "", "data": b""},
        "uv_coordinates": [], "text": "", "mesh_resource": "",
        "mesh_file": {"filename": "", "data": b""}, "mesh_use_embedded_materials": False,
    }


def _circle(radius: float, cx: float = 0.0, cy: float = 0.0) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS + 1)
    return np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a),
                            np.zeros_like(a)])


class MarkerStream:
    """Builds the ``~/markers`` MarkerArray from blocks, about ``MARKER_RATE`` times a second.

    Args:
        config: the rig's Config (geometry, bearing, sampling).
        enabled: start with markers on (``markers`` key).
    """

    def __init__(self, config, enabled: bool = False):
        self.config = config
        self.enabled = bool(enabled)
        self._clear = False
        fs = config.sampling.rate
        self._period = fs / MARKER_RATE                      # samples between markers
        self._stride = max(1, int(round(fs / ORBIT_POINT_RATE)))
        keep = max(2, int(round(ORBIT_SECONDS * fs / self._stride)))
        self._paths = {name: collections.deque(maxlen=keep) for name in BEARINGS + ("disk",)}

    def set_enabled(self, on: bool) -> None:
        """Turn markers on or off; turning them off sends one DELETEALL."""
        on = bool(on)
        if self.enabled and not on:
            self._clear = True
        self.enabled = on

    def due(self, start: int, n: int) -> bool:
        """Whether the block of samples [start, start + n) carries markers."""
        k = math.ceil(start / self._period - 1e-9)
        return k * self._period < start + n - 1e-9

    def messages(self, block, truth) -> list[OutMessage]:
        """The MarkerArray of ``block`` (empty list when not due or off)."""
        t_end = block.t0 + block.n / block.sample_rate
        if self._clear:
            self._clear = False
            for path in self._paths.values():
                path.clear()
            clear = _marker(RIG_FRAME, t_end, "", ARROW, action=DELETEALL)
            return [OutMessage("markers", MARKER_ARRAY, t_end, {"markers": [clear]})]
        if not self.enabled:
            return []
        first = (-block.start) % self._stride
        for name, path in self._paths.items():
            path.extend(map(tuple, block.channels[f"{name}/displacement"][first::self._stride]))
        if not self.due(block.start, block.n):
            return []
        return [OutMessage("markers", MARKER_ARRAY, t_end,
                           {"markers": self.markers(block, truth, t_end)})]

    def markers(self, block, truth, t: float) -> list[dict]:
        """Every marker at the block's last sample (stamped ``t``)."""
        g, b = self.config.geometry, self.config.bearing
        scale = g.orbit_scale
        phi = float(block.channels["shaft/angle"][-1])
        phic = float(block.channels["cage/angle"][-1])
        # Every array starts by clearing the last: a defect removed at runtime leaves no
        # stale marker behind.
        reach = SHAFT_REACH * b.pitch_diameter
        lo = min(0.0, g.disk_position - 0.5 * g.disk_width) - reach
        hi = max(g.bearing_span, g.disk_position + 0.5 * g.disk_width) + reach
        out = [
            _marker(RIG_FRAME, t, "", ARROW, action=DELETEALL),
            _marker("left_bearing", t, "shaft", CYLINDER, position=(0.0, 0.0, 0.5 * (lo + hi)),
                    scale=(g.shaft_diameter, g.shaft_diameter, hi - lo), color=_STEEL),
        ]
        disk = block.channels["disk/displacement"][-1] * scale
        out.append(_marker("disk", t, "disk", CYLINDER, position=(disk[0], disk[1], 0.0),
                           scale=(g.disk_diameter, g.disk_diameter, g.disk_width),
                           color=_DISK))
        # The arrow on the disk's face points along the shaft angle: it shows the turning.
        r = MARK_LENGTH * g.disk_diameter
        face = 0.5 * g.disk_width + MARK_GAP
        out.append(_marker("disk", t, "shaft_mark", ARROW, scale=(MARK_SHAFT, MARK_HEAD, 0.0),
                           color=_MARK,
                           points=[(disk[0], disk[1], face),
                                   (disk[0] + r * math.cos(phi), disk[1] + r * math.sin(phi),
                                    face)]))
        r_out = 0.5 * (b.pitch_diameter + b.ball_diameter)
        r_in = 0.5 * (b.pitch_diameter - b.ball_diameter)
        r_pitch = 0.5 * b.pitch_diameter
        ball_angles = phic + 2.0 * math.pi * np.arange(b.ball_count) / b.ball_count
        balls = np.column_stack([r_pitch * np.cos(ball_angles), r_pitch * np.sin(ball_angles),
                                 np.zeros(b.ball_count)])
        faults = truth.faults if truth is not None else ()
        for bearing in BEARINGS:
            frame = f"{bearing}_bearing"
            journal = block.channels[f"{bearing}/displacement"][-1]
            path = np.asarray(self._paths[bearing], dtype=float)
            centre = path.mean(axis=0) if len(path) else journal
            jx, jy = (journal - centre) * scale
            out.append(_marker(frame, t, f"{bearing}/outer_ring", LINE_STRIP,
                               scale=(RING_LINE, 0.0, 0.0), color=_RING, points=_circle(r_out)))
            out.append(_marker(frame, t, f"{bearing}/inner_ring", LINE_STRIP,
                               scale=(RING_LINE, 0.0, 0.0), color=_RING,
                               points=_circle(r_in, jx, jy)))
            colors = [_BALL] * b.ball_count
            for f in faults:
                if f.defect.bearing == bearing and f.defect.kind == "ball":
                    colors[f.defect.ball_index] = _RED
            out.append(_marker(frame, t, f"{bearing}/balls", SPHERE_LIST,
                               scale=(b.ball_diameter,) * 3, color=_BALL, points=balls,
                               colors=colors))
            orbit = np.zeros((len(path), 3))
            if len(path):
                orbit[:, :2] = (path - centre) * scale
            out.append(_marker(frame, t, f"{bearing}/orbit", LINE_STRIP,
                               scale=(ORBIT_LINE, 0.0, 0.0), color=_ORBIT, points=orbit))
            for k, f in enumerate(faults):
                d = f.defect
                if d.bearing != bearing:
                    continue
                size = max(d.diameter, DEFECT_MIN * b.ball_diameter)
                if d.kind == "inner":
                    a = phi + d.start_angle
                    where = (jx + r_in * math.cos(a), jy + r_in * math.sin(a), 0.0)
                elif d.kind == "outer":
                    where = (r_out * math.cos(d.start_angle), r_out * math.sin(d.start_angle),
                             0.0)
                else:
                    where = tuple(balls[d.ball_index])
                    size = BALL_DEFECT * b.ball_diameter
                out.append(_marker(frame, t, "defect", SPHERE, position=where,
                                   scale=(size,) * 3, color=_RED, marker_id=k))
        return out
