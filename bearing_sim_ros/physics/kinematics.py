"""Rolling-element bearing kinematics: cage speed and characteristic frequencies.

The outer ring is fixed and the inner ring turns with the shaft. With
``r = (d / D) cos(alpha)`` (ball diameter d, pitch diameter D, contact angle
alpha) and shaft rotation frequency f_R:

* FTF  = f_R / 2 (1 - r)            cage (fundamental train) frequency
* BPFO = N_b f_R / 2 (1 - r)        ball pass, outer race
* BPFI = N_b f_R / 2 (1 + r)        ball pass, inner race
* BSF  = D / (2 d) f_R (1 - r^2)    ball spin; a ball defect strikes at 2 BSF

For the paper's JIS 6306 (D = 52 mm, d = 11.9 mm, N_b = 8, alpha = 0):

>>> ratios = frequency_ratios(0.052, 0.0119, 8, 0.0)
>>> round(ratios.bpfi, 4), round(ratios.bpfo, 4), round(ratios.ftf, 5), round(ratios.bsf, 4)
(4.9154, 3.0846, 0.38558, 2.0705)
>>> round(characteristic_frequencies(300.0, 0.052, 0.0119, 8, 0.0).bpfi, 3)
234.692
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["Frequencies", "frequency_ratios", "characteristic_frequencies", "cage_ratio",
           "spin_ratio"]


@dataclass(frozen=True)
class Frequencies:
    """Characteristic frequencies (Hz), or their ratios to f_R when ``shaft`` is 1."""

    shaft: float
    ftf: float
    bpfo: float
    bpfi: float
    bsf: float

    @property
    def two_bsf(self) -> float:
        """Twice the ball spin frequency: the impact rate of a ball defect (Hz)."""
        return 2.0 * self.bsf

    def as_dict(self) -> dict[str, float]:
        """Name -> value, including ``two_bsf``."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["two_bsf"] = self.two_bsf
        return out

    def scaled(self, factor: float) -> Frequencies:
        """Every frequency multiplied by ``factor``."""
        return Frequencies(*(getattr(self, f.name) * factor for f in fields(self)))


def cage_ratio(pitch_diameter: float, ball_diameter: float, contact_angle: float) -> float:
    """Cage speed over shaft speed, w_c / w = (1 - d/D cos(alpha)) / 2 (dimensionless)."""
    r = ball_diameter / pitch_diameter * math.cos(contact_angle)
    return 0.5 * (1.0 - r)


def spin_ratio(pitch_diameter: float, ball_diameter: float, contact_angle: float) -> float:
    """Ball spin speed (about its own axis, relative to the cage) over shaft speed."""
    r = ball_diameter / pitch_diameter * math.cos(contact_angle)
    return pitch_diameter / (2.0 * ball_diameter) * (1.0 - r * r)


def frequency_ratios(pitch_diameter: float, ball_diameter: float, ball_count: int,
                     contact_angle: float) -> Frequencies:
    """Characteristic frequencies divided by the shaft frequency f_R (dimensionless).

    Args:
        pitch_diameter: D (m).
        ball_diameter: d (m).
        ball_count: N_b.
        contact_angle: alpha (rad).
    """
    r = ball_diameter / pitch_diameter * math.cos(contact_angle)
    return Frequencies(
        shaft=1.0,
        ftf=0.5 * (1.0 - r),
        bpfo=0.5 * ball_count * (1.0 - r),
        bpfi=0.5 * ball_count * (1.0 + r),
        bsf=spin_ratio(pitch_diameter, ball_diameter, contact_angle),
    )


def characteristic_frequencies(speed: float, pitch_diameter: float, ball_diameter: float,
                               ball_count: int, contact_angle: float) -> Frequencies:
    """Characteristic frequencies (Hz) at shaft speed ``speed`` (rad/s)."""
    ratios = frequency_ratios(pitch_diameter, ball_diameter, ball_count, contact_angle)
    return ratios.scaled(speed / (2.0 * math.pi))
