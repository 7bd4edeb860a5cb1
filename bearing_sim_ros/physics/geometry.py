"""Where the rig's parts sit in space: the ``geometry`` group, for frames and markers.

The lumped model (paper Fig. 1) needs no axial positions: the shaft is a
spring between the journals and the disk. A ROS system still has to know
where the bearings are, to place the accelerometers' ``left_bearing`` and
``right_bearing`` frames, and a 3D view needs sizes to draw. These keys give
them. Nothing in the physics reads them, so they never change a signal.

Frames (REP 103: x forward, y left, z up; metres, radians):

- ``rig``: fixed to the bed, under the left bearing. x runs along the shaft
  from the left bearing to the right one, z is up.
- ``left_bearing``, ``right_bearing``: the housing centres, on the shaft axis
  at ``shaft_height``, ``bearing_span`` apart. Their axes are the model's:
  x horizontal across the shaft, y vertical up (gravity along -y, as the Imu
  messages report it) and z along the shaft (rig x). So a bearing frame is
  the rig frame turned by 120 degrees about (1, 1, 1): quaternion
  (x, y, z, w) = (0.5, 0.5, 0.5, 0.5).
- ``disk``: the disk's centre, ``disk_position`` from the left bearing along
  the shaft, with the bearings' axes.

No ROS imports here.
"""

from __future__ import annotations

from dataclasses import dataclass

from .params import ParameterError, Validated, spec

__all__ = ["GeometryParams", "RIG_FRAME", "FRAMES", "MODEL_AXES", "frame_poses"]

RIG_FRAME = "rig"
#: Child frames of ``rig`` on /tf_static, in the order they are published.
FRAMES = ("left_bearing", "right_bearing", "disk")
#: Orientation of every child frame in ``rig`` (x, y, z, w): model x -> rig y,
#: model y -> rig z, model z (the shaft axis) -> rig x.
MODEL_AXES = (0.5, 0.5, 0.5, 0.5)


@dataclass(frozen=True)
class GeometryParams(Validated):
    """Positions and sizes of the rig's parts (frames and markers only; no physics)."""

    GROUP = "geometry"
    bearing_span: float = spec(0.4, "m", "distance between the two bearing centres along "
                               "the shaft (frames and markers only)", gt=0, le=20)
    disk_position: float = spec(0.2, "m", "disk centre along the shaft from the left bearing "
                                "(outside [0, bearing_span] for an overhung disk)", ge=-20,
                                le=20)
    shaft_height: float = spec(0.15, "m", "height of the shaft axis above the rig frame's "
                               "origin (the bed)", ge=0, le=20)
    shaft_diameter: float = spec(0.03, "m", "shaft diameter, drawn in the markers (must be "
                                 "< bearing.pitch_diameter - bearing.ball_diameter)", gt=0)
    disk_diameter: float = spec(0.3, "m", "disk diameter, drawn in the markers", gt=0, le=20)
    disk_width: float = spec(0.058, "m", "disk width along the shaft, drawn in the markers",
                             gt=0, le=20)
    orbit_scale: float = spec(1000.0, "", "factor the markers magnify the journal and disk "
                              "motion by (their orbits are micrometres)", gt=0, le=1e7)

    def check_fits(self, bearing) -> None:
        """Raise ParameterError when the shaft does not fit through the bearing's inner ring."""
        bore = bearing.pitch_diameter - bearing.ball_diameter
        if self.shaft_diameter >= bore:
            raise ParameterError(
                f"geometry.shaft_diameter = {self.shaft_diameter!r}: must be < "
                f"bearing.pitch_diameter - bearing.ball_diameter = {bore:.6g} m (the inner "
                "race)")


def frame_poses(geometry: GeometryParams) -> dict[str, tuple[tuple, tuple]]:
    """Frame name -> (translation (x, y, z) in ``rig`` in m, rotation (x, y, z, w))."""
    h = geometry.shaft_height
    return {
        "left_bearing": ((0.0, 0.0, h), MODEL_AXES),
        "right_bearing": ((geometry.bearing_span, 0.0, h), MODEL_AXES),
        "disk": ((geometry.disk_position, 0.0, h), MODEL_AXES),
    }
