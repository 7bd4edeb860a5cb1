"""The rotor-bearing model: packed parameters, equilibrium, linear modes.

The equations (model.md, the paper's eq. with its errors corrected)::

    mR xR'' + cb xR' + k (xR - xp)               = FxR
    mR yR'' + cb yR' + k (yR - yp)               = FyR - mR g
    mp xp'' + cp xp' + k (xp - xR) + k (xp - xL) = mp e (w^2 cos phi + w' sin phi)
    mp yp'' + cp yp' + k (yp - yR) + k (yp - yL) = mp e (w^2 sin phi - w' cos phi) - mp g
    mL xL'' + cb xL' + k (xL - xp)               = FxL
    mL yL'' + cb yL' + k (yL - yp)               = FyL - mL g

The paper's unbalance term is ``mp e w^2 (cos, sin)``; the ``w'`` terms are the
tangential part that appears when the speed changes, zero at constant speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernel
from .defects import DefectTable, build_table
from .params import BearingParams, ParameterError, RotorParams

__all__ = ["RotorBearingModel", "StepLimit", "rk4_stable_scale"]

#: The six positions of the state, as a user would name them.
DOF_NAMES = ("right bearing x", "right bearing y", "disk x", "disk y", "left bearing x",
             "left bearing y")


def rk4_stable_scale(direction: complex) -> float:
    """Largest s with |R(s d)| <= 1 for classical RK4, on the ray of unit complex ``direction``.

    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 is RK4's amplification factor for
    y' = lambda y with z = h lambda. On the imaginary axis the limit is
    2 sqrt(2) = 2.828; on the negative real axis 2.785.

    >>> round(rk4_stable_scale(1j), 3), round(rk4_stable_scale(-1.0), 3)
    (2.828, 2.785)
    """
    s = np.linspace(0.0, 4.0, 40001)[1:]
    z = s * direction
    r = np.abs(1 + z * (1 + z * (0.5 + z * (1 / 6 + z / 24))))
    # The region lies within |z| < 3, so every ray has left it by s = 4.
    bad = np.nonzero(r > 1.0 + 1e-12)[0]
    if bad[0] == 0:
        return 0.0
    # Refine the crossing between the last good and the first bad point.
    lo, hi = float(s[bad[0] - 1]), float(s[bad[0]])
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        zm = mid * direction
        if abs(1 + zm * (1 + zm * (0.5 + zm * (1 / 6 + zm / 24)))) > 1.0 + 1e-12:
            hi = mid
        else:
            lo = mid
    return lo


def _damped_newton(residual, newton_step, q, *, tol: float, iterations: int = 60):
    """Newton's method with step halving; the root, or None if it does not converge."""
    try:
        f = residual(q)
        for _ in range(iterations):
            norm = float(np.max(np.abs(f)))
            if not math.isfinite(norm):
                return None
            if norm < tol:
                return q
            _, step = newton_step(q)
            for _ in range(30):                    # halve until the residual falls
                trial = q - step
                f_trial = residual(trial)
                if float(np.max(np.abs(f_trial))) < norm:
                    break
                step = 0.5 * step
            else:
                return None
            q, f = trial, f_trial
    except np.linalg.LinAlgError:
        return None
    return None


def _mode_frequency(lam: complex) -> float:
    """Frequency (Hz) of an eigenvalue: its damped frequency, or |lambda| / 2 pi if real."""
    return abs(lam.imag) / (2 * math.pi) or abs(lam) / (2 * math.pi)


def _dominant_dofs(vectors: np.ndarray) -> str:
    """The positions that dominate the modes whose eigenvectors are the columns of ``vectors``.

    A symmetric mode moves both journals alike, and a basis of a degenerate
    subspace is arbitrary, so one eigenvector's largest entry must not decide:
    rounding would pick it. Each eigenvector, scaled to unit length over the
    positions, adds its squared entries to a share per position (for an
    orthonormal basis of a tied subspace, the diagonal of its projector: the
    same for every basis). Every position with at least half the largest share
    is named, in the fixed order of ``DOF_NAMES``.

    >>> _dominant_dofs(np.array([[1.0, 1.0], [0, 0], [0, 0], [0, 0], [1.0, -1.0], [0, 0]]))
    'right bearing x and left bearing x'
    >>> _dominant_dofs(np.array([[0.0], [1.0], [0.0], [0.25], [0.0], [1.0 + 1e-12]]))
    'right bearing y and left bearing y'
    """
    v = np.abs(vectors) ** 2
    share = np.sum(v / np.sum(v, axis=0), axis=1)
    return " and ".join(DOF_NAMES[i] for i in range(6) if share[i] >= 0.5 * share.max())


@dataclass(frozen=True)
class StepLimit:
    """The RK4 step limit set by the stiffest linear mode at the static equilibrium."""

    max_step: float     # s, largest stable internal step
    frequency: float    # Hz, of the limiting mode
    dof: str            # the position that dominates that mode


@dataclass
class RotorBearingModel:
    """Packed, kernel-ready form of the rotor and bearing parameters."""

    rotor: RotorParams
    bearing: BearingParams

    def __post_init__(self):
        r, b = self.rotor, self.bearing
        self.params = np.zeros(kernel.N_PARAMS)
        P = kernel.P
        self.params[P["m_right"]] = r.bearing_mass_right
        self.params[P["m_left"]] = r.bearing_mass_left
        self.params[P["m_disk"]] = r.disk_mass
        self.params[P["k"]] = r.shaft_stiffness
        self.params[P["c_bearing"]] = r.bearing_damping
        self.params[P["c_disk"]] = r.disk_damping
        self.params[P["e"]] = r.eccentricity
        self.params[P["g"]] = r.gravity
        self.params[P["gamma"]] = b.clearance
        self.params[P["kb_left"]] = b.contact_stiffness
        self.params[P["kb_right"]] = b.contact_stiffness
        self.params[P["load_x"]] = r.external_load_x
        self.params[P["load_y"]] = r.external_load_y
        offsets = 2.0 * math.pi * np.arange(b.ball_count) / b.ball_count
        self.ball_cos = np.cos(offsets)
        self.ball_sin = np.sin(offsets)

    @property
    def ball_count(self) -> int:
        return self.bearing.ball_count

    def set_eccentricity(self, e: float) -> None:
        """Change the disk eccentricity e (m) in place; takes effect at the next call."""
        self.params[kernel.P["e"]] = e

    def set_load(self, fx: float, fy: float) -> None:
        """Change the extra static force on the disk (N); takes effect at the next call."""
        self.params[kernel.P["load_x"]] = fx
        self.params[kernel.P["load_y"]] = fy

    def table(self, defects) -> DefectTable:
        """Kernel defect table for this bearing geometry."""
        return build_table(defects, self.bearing)

    def derivative(self, y, phi=0.0, phic=0.0, w=0.0, alpha=0.0, u_left=None,
                   u_right=None):
        """State derivative and bearing forces (N) [FxL, FyL, FxR, FyR] at one instant."""
        nb = self.ball_count
        u_l = np.zeros(nb) if u_left is None else np.asarray(u_left, float)
        u_r = np.zeros(nb) if u_right is None else np.asarray(u_right, float)
        return kernel.rhs_forces(np.asarray(y, float), phi, phic, w, alpha, self.params, nb,
                                 self.ball_cos, self.ball_sin, u_l, u_r)

    def static_equilibrium(self, cage_angle: float = 0.0) -> np.ndarray:
        """Rest state (12,): e = 0, w = 0, no defect, cage at ``cage_angle``, under gravity and
        the configured external load."""
        r, b = self.rotor, self.bearing
        saved = self.params.copy()
        self.params[kernel.P["e"]] = 0.0
        try:
            extra = max(-r.external_load_y, 0.0) / 2
            w_l = (r.bearing_mass_left + 0.5 * r.disk_mass) * r.gravity + extra
            w_r = (r.bearing_mass_right + 0.5 * r.disk_mass) * r.gravity + extra
            # Guess: the bottom ball alone carries the load.
            y_l = -(b.clearance + (w_l / b.contact_stiffness) ** (2 / 3))
            y_r = -(b.clearance + (w_r / b.contact_stiffness) ** (2 / 3))
            y_p = 0.5 * (y_l + y_r) - r.disk_mass * r.gravity / (2 * r.shaft_stiffness)
            guess = np.array([0.0, y_r, 0.0, y_p, 0.0, y_l])
            scale = max(abs(y_p), 1e-9)

            def residual(q):
                y = np.concatenate([q * scale, np.zeros(6)])
                dy, _ = self.derivative(y, phic=cage_angle)
                return dy[6:12]

            def newton_step(q):
                f = residual(q)
                jac = np.empty((6, 6))
                for i in range(6):
                    dq = np.zeros(6)
                    dq[i] = 1e-7
                    jac[:, i] = (residual(q + dq) - residual(q - dq)) / 2e-7
                return f, np.linalg.solve(jac, f)

            # Damped Newton from the guess; scipy's hybrid solver (a 0.4 s import) only
            # if that fails. The same five polishing steps follow either way.
            q = _damped_newton(residual, newton_step, guess / scale, tol=1e-9 * r.gravity)
            if q is None:
                from scipy import optimize
                q = optimize.root(residual, guess / scale, method="hybr", tol=1e-14).x
            for _ in range(5):
                try:
                    _, step = newton_step(q)
                except np.linalg.LinAlgError:
                    break               # flat to double precision: keep the root found
                q = q - step
            y0 = np.concatenate([q * scale, np.zeros(6)])
            rest = residual(q)              # accelerations left over (m/s^2)
            if not (np.all(np.isfinite(y0)) and np.max(np.abs(rest)) < 1e-3 * max(r.gravity,
                                                                                1.0)):
                raise ParameterError(
                    f"bearing.contact_stiffness = {b.contact_stiffness!r}, rotor.shaft_stiffness ="
                    f" {r.shaft_stiffness!r}: no static equilibrium found (residual "
                    f"{np.max(np.abs(rest)):.3g} m/s^2); choose stiffnesses within a few decades "
                    "of the paper's 1.334e10 N/m^1.5 and 2.5e7 N/m")
            return y0
        finally:
            self.params[:] = saved

    def jacobian(self, y0: np.ndarray, cage_angle: float = 0.0) -> np.ndarray:
        """d(dy/dt)/dy (12 x 12, SI) at rest in state ``y0``, by central differences."""
        jac = np.empty((12, 12))
        for i in range(12):
            dq = np.zeros(12)
            dq[i] = 1e-10 if i < 6 else 1e-6
            a_plus, _ = self.derivative(y0 + dq, phic=cage_angle)
            a_minus, _ = self.derivative(y0 - dq, phic=cage_angle)
            jac[:, i] = (a_plus - a_minus) / (2 * dq[i])
        return jac

    def check_static(self, y0: np.ndarray, limit: float) -> None:
        """Refuse parameters whose rest position already leaves the model's range.

        Raises:
            ParameterError: naming the stiffness that cannot carry the load, its
                value and the least value that would keep the rest position
                within ``limit`` (m) of centre.
        """
        if np.all(np.isfinite(y0[:6])) and np.max(np.abs(y0[:6])) < limit:
            return
        r, b = self.rotor, self.bearing
        q = np.nan_to_num(np.abs(y0[:6]), nan=math.inf)
        journals = [0, 1, 4, 5]
        i = max(journals, key=lambda j: q[j])
        # A symmetric rotor's journals sit alike to rounding: name every one that ties.
        tied = [DOF_NAMES[j] for j in journals if q[j] >= q[i] * (1.0 - self.TIE_RTOL)]
        where = " and the ".join(tied) + (" sit" if len(tied) > 1 else " sits")
        if q[i] >= limit:
            load = (max(r.bearing_mass_left, r.bearing_mass_right) + 0.5 * r.disk_mass) \
                * r.gravity + 0.5 * math.hypot(r.external_load_x, r.external_load_y)
            need = load / max(limit - b.clearance, 1e-12) ** 1.5
            raise ParameterError(
                f"bearing.contact_stiffness = {b.contact_stiffness!r}: too soft to carry the "
                f"static load; at rest the {where} {q[i]:.3g} m from centre, the model"
                f" allows {limit:g} m; needs >= {need:.2g} N/m^1.5 with these loads")
        i = 2 if q[2] >= q[3] else 3
        weight = math.hypot(r.external_load_x, r.disk_mass * r.gravity - r.external_load_y)
        need = weight / (2.0 * limit)
        raise ParameterError(
            f"rotor.shaft_stiffness = {r.shaft_stiffness!r}: too soft for the disk's load; at rest"
            f" the {DOF_NAMES[i]} sits {q[i]:.3g} m from centre, the model allows {limit:g} m; "
            f"needs >= {need:.2g} N/m with these loads")

    #: Modes whose stable steps agree to this relative tolerance are one degenerate mode:
    #: a symmetric rotor's two bearing modes tie to rounding, and which of them LAPACK
    #: returns first depends on the CPU's kernels, not on the physics.
    TIE_RTOL = 1e-6

    def step_limit(self, y0: np.ndarray, cage_angle: float = 0.0) -> StepLimit:
        """Largest stable RK4 step (s) for the motion linearised about the rest state ``y0``.

        Every eigenvalue lambda of the Jacobian must keep h lambda inside RK4's
        stability region; the one that needs the smallest h names the mode.
        Modes that tie with it (``TIE_RTOL``) are named together, so the result
        does not depend on the order in which the eigensolver returns them.
        """
        lam, vec = np.linalg.eig(self.jacobian(y0, cage_angle))
        steps = np.full(lam.size, math.inf)
        for k in range(lam.size):
            mag = abs(lam[k])
            # Rigid, or physically unstable: not the step's to limit. An undamped mode's
            # real part is 0 only up to rounding (+-1e-18 of |lambda| ~ 5000 s^-1), and
            # must not count as unstable.
            if mag == 0.0 or lam[k].real > 1e-9 * mag:
                continue
            steps[k] = rk4_stable_scale(lam[k] / mag) / mag
        h = float(np.min(steps))
        if not math.isfinite(h):
            return StepLimit(math.inf, 0.0, "")
        tied = np.nonzero(steps <= h * (1.0 + self.TIE_RTOL))[0]
        return StepLimit(h, float(max(_mode_frequency(lam[k]) for k in tied)),
                         _dominant_dofs(vec[:6, tied]))

    def linear_modes(self, cage_angle: float = 0.0) -> np.ndarray:
        """Undamped natural frequencies (Hz) linearised about the static equilibrium."""
        y0 = self.static_equilibrium(cage_angle)
        masses = np.array([self.rotor.bearing_mass_right] * 2 + [self.rotor.disk_mass] * 2
                          + [self.rotor.bearing_mass_left] * 2)
        stiff = np.empty((6, 6))
        for i in range(6):
            dq = np.zeros(12)
            dq[i] = 1e-10
            a_plus, _ = self.derivative(y0 + dq, phic=cage_angle)
            a_minus, _ = self.derivative(y0 - dq, phic=cage_angle)
            stiff[:, i] = -(a_plus[6:] - a_minus[6:]) / 2e-10 * masses
        stiff = 0.5 * (stiff + stiff.T)
        m_half = np.diag(1.0 / np.sqrt(masses))
        eig = np.linalg.eigvalsh(m_half @ stiff @ m_half)
        return np.sort(np.sqrt(np.maximum(eig, 0.0)) / (2 * math.pi))
