"""Top-level (ungrouped) rig settings: streaming, pacing and sinks.

They live beside the physics groups in the same YAML so that one file drives
both the node and the CLI; the CLI ignores the ones that only make sense live.
"""

from __future__ import annotations

from dataclasses import dataclass

from .physics.params import Validated, spec

__all__ = ["RigParams", "RERUN_MODES"]

RERUN_MODES = ("off", "serve", "save", "connect")


@dataclass(frozen=True)
class RigParams(Validated):
    """Settings of the live node and its sinks."""

    GROUP = ""
    imu_rate: float = spec(200.0, "Hz", "sensor_msgs/Imu rate per bearing (0 = off)", ge=0,
                           le=5000)
    publish_clock: bool = spec(False, "", "publish simulation time on /clock")
    real_time_factor: float = spec(1.0, "", "simulated seconds per wall second "
                                   "(0 = as fast as possible)", ge=0, le=1000)
