"""A straight numpy transcription of the equations, for cross-checks only.

This is deliberately the naive form: a right-hand side written directly from
the paper's equations (with model.md's corrections), the defect window tested
at every call, to be handed to ``scipy.integrate.solve_ivp``. It shares no code
with the compiled kernel, so agreement between the two is evidence for both.
The benchmark also times it as the "naive transcription" baseline.
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import cage_ratio

__all__ = ["ReferenceModel"]


class ReferenceModel:
    """Constant-speed model with at most one inner-race defect (paper case).

    Args:
        rotor, bearing: parameter groups (SI).
        speed: shaft speed w (rad/s), constant.
        defect_width: window beta (rad), or 0 for no defect.
        defect_drop: compression drop u (m).
        defect_bearing: ``left`` or ``right``.
        defect_start: defect angle at t = 0 (rad).
    """

    def __init__(self, rotor, bearing, speed, defect_width=0.0, defect_drop=0.0,
                 defect_bearing="right", defect_start=0.0):
        self.r = rotor
        self.b = bearing
        self.w = speed
        self.wc = speed * cage_ratio(bearing.pitch_diameter, bearing.ball_diameter,
                                     bearing.contact_angle)
        self.beta = defect_width
        self.u = defect_drop
        self.defect_bearing = defect_bearing
        self.start = defect_start
        self.offsets = 2 * np.pi * np.arange(bearing.ball_count) / bearing.ball_count

    def drops(self, t: float) -> np.ndarray:
        """u_i (m) of each ball of the defective bearing at time t (s)."""
        theta = self.wc * t + self.offsets
        rel = np.mod(theta - self.w * t - self.start, 2 * np.pi)
        return np.where(rel <= self.beta, self.u, 0.0) if self.beta > 0 else np.zeros_like(rel)

    def switching_times(self, t0: float, t1: float) -> np.ndarray:
        """Times in (t0, t1) at which a ball enters or leaves the defect (s)."""
        if self.beta <= 0:
            return np.empty(0)
        rate = self.wc - self.w          # d(rel)/dt < 0
        out = []
        for off in self.offsets:
            c = off - self.start
            for edge in (0.0, self.beta):
                # rate t + c = edge + 2 pi m
                m_lo = math.ceil((rate * t1 + c - edge) / (2 * np.pi))
                m_hi = math.floor((rate * t0 + c - edge) / (2 * np.pi))
                for m in range(m_lo, m_hi + 1):
                    t = (edge + 2 * np.pi * m - c) / rate
                    if t0 < t < t1:
                        out.append(t)
        return np.sort(np.array(out))

    def _contact(self, x, y, theta, u):
        d = x * np.cos(theta) + y * np.sin(theta) - self.b.clearance - u
        f = self.b.contact_stiffness * np.maximum(d, 0.0) ** 1.5
        return -np.sum(f * np.cos(theta)), -np.sum(f * np.sin(theta))

    def rhs(self, t, s, u_override=None):
        """ds/dt for s = [xR, yR, xp, yp, xL, yL, velocities]."""
        r = self.r
        xR, yR, xp, yp, xL, yL = s[:6]
        vxR, vyR, vxp, vyp, vxL, vyL = s[6:]
        theta = self.wc * t + self.offsets
        u = self.drops(t) if u_override is None else u_override
        zero = np.zeros_like(u)
        FxR, FyR = self._contact(xR, yR, theta, u if self.defect_bearing == "right" else zero)
        FxL, FyL = self._contact(xL, yL, theta, u if self.defect_bearing == "left" else zero)
        k, cb, cp, g = r.shaft_stiffness, r.bearing_damping, r.disk_damping, r.gravity
        mR, mL, mp, e = r.bearing_mass_right, r.bearing_mass_left, r.disk_mass, r.eccentricity
        phi = self.w * t
        return np.array([
            vxR, vyR, vxp, vyp, vxL, vyL,
            (FxR - cb * vxR - k * (xR - xp)) / mR,
            (FyR - cb * vyR - k * (yR - yp)) / mR - g,
            (mp * e * self.w ** 2 * math.cos(phi) - cp * vxp - k * (xp - xR) - k * (xp - xL)) / mp,
            (mp * e * self.w ** 2 * math.sin(phi) - cp * vyp - k * (yp - yR) - k * (yp - yL)) / mp
            - g,
            (FxL - cb * vxL - k * (xL - xp)) / mL,
            (FyL - cb * vyL - k * (yL - yp)) / mL - g,
        ])
