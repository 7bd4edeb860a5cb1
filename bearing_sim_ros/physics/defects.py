"""Localised defects as clearance windows.

A defect makes ball ``i`` lose compression ``u`` (m) while a phase angle
``rho_i`` lies in a window ``[0, beta]`` modulo a period ``P``. The phase is a
linear form of the shaft angle phi and the cage angle phi_c, both integrals of
speed::

    rho_i = A phi + B phi_c + C + G 2 pi i / N_b

| kind  | rho_i                                  | A     | B     | G | P    |
|-------|----------------------------------------|-------|-------|---|------|
| inner | theta_i - phi - phi_d0 (turns w/ shaft) | -1    | 1     | 1 | 2 pi |
| outer | theta_i - phi_d0 (fixed to ground)      | 0     | 1     | 1 | 2 pi |
| ball  | spin angle of ball j - phi_d0           | s     | -s    | 0 | pi   |

with ``theta_i = phi_c + 2 pi i / N_b`` and the spin factor
``s = (D/d)(1 - d/D cos(alpha))`` (the ball rolls on the inner race at
``w - w_c``). A ball defect has period pi because it meets the outer race and,
half a spin later, the inner race. Because every window edge is a known
function of the two angles, the stepping kernel can land its steps on them.

The drop is the sag of a chord of length l under a ball of diameter d (paper
eq. for u_i), capped by the pit depth::

    >>> round(compression_drop(0.5e-3, 1e-3, 11.9e-3) * 1e6, 4)
    5.2544
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .names import ANGLE_MODES, BEARINGS, ParameterError

__all__ = ["Defect", "DefectTable", "compression_drop", "window_angle", "build_table",
           "parse_defect", "format_defect", "load_zone_fraction"]

KINDS = ("inner", "outer", "ball")


def compression_drop(diameter: float, depth: float, ball_diameter: float) -> float:
    """Compression a ball loses over the pit, u = d/2 - sqrt((d/2)^2 - (l/2)^2), at most h (m)."""
    half_d = 0.5 * ball_diameter
    sag = half_d - math.sqrt(half_d * half_d - 0.25 * diameter * diameter)
    return min(depth, sag)


def window_angle(kind: str, diameter: float, mode: str, pitch_diameter: float,
                 ball_diameter: float, contact_angle: float,
                 inner_race_diameter: float) -> float:
    """Angular width beta (rad) of the defect window in its phase coordinate.

    ``geometric`` is the full angle subtended by a chord l on the race (or the
    ball): 2 arcsin(l / diameter). ``paper`` is the paper's literal
    beta = arcsin(l / D_i) for the inner race, and the same half-chord-over-
    doubled-diameter form for the outer race and the ball.
    """
    dc = ball_diameter * math.cos(contact_angle)
    race = {"inner": pitch_diameter - dc, "outer": pitch_diameter + dc,
            "ball": ball_diameter}[kind]
    if mode == "geometric":
        return 2.0 * math.asin(diameter / race)
    if kind == "inner":
        return math.asin(diameter / inner_race_diameter)
    return math.asin(diameter / (2.0 * race))


@dataclass(frozen=True)
class Defect:
    """One localised defect.

    Attributes:
        kind: ``inner``, ``outer`` or ``ball``.
        bearing: ``left`` or ``right``.
        diameter: defect diameter l (m).
        depth: pit depth h (m).
        angle_mode: ``paper`` or ``geometric``.
        start_angle: defect angle at t = 0 (rad).
        ball_index: the ball that carries a ball defect (0-based).
    """

    kind: str
    bearing: str
    diameter: float
    depth: float
    angle_mode: str = "geometric"
    start_angle: float = 0.0
    ball_index: int = 0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ParameterError(f"fault.type = {self.kind!r}: one of {', '.join(KINDS)}")
        if self.bearing not in BEARINGS:
            raise ParameterError(f"fault.bearing = {self.bearing!r}: one of left, right")
        if self.angle_mode not in ANGLE_MODES:
            raise ParameterError(f"fault.angle_mode = {self.angle_mode!r}: one of paper, "
                                 "geometric")
        for name in ("diameter", "depth"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"fault.{name} = {v!r}: must be > 0 m")


_OPTIONS = {"depth": ("depth", float), "angle": ("start_angle", float),
            "mode": ("angle_mode", str), "ball": ("ball_index", int)}


def parse_defect(entry: str) -> Defect:
    """A Defect from ``"KIND BEARING DIAMETER [depth=H] [angle=RAD] [mode=M] [ball=I]"``.

    >>> parse_defect("outer left 1e-3 angle=4.712")
    Defect(kind='outer', bearing='left', diameter=0.001, depth=0.001, angle_mode='geometric', start_angle=4.712, ball_index=0)
    """
    parts = entry.split()
    where = f"fault.additional entry {entry!r}"
    if len(parts) < 3:
        raise ParameterError(f"{where}: expected 'KIND BEARING DIAMETER [depth=H] [angle=RAD] "
                             "[mode=paper|geometric] [ball=I]'")
    kind, bearing, diameter = parts[:3]
    kw = {"depth": 1e-3, "start_angle": 3 * math.pi / 2 if kind == "outer" else 0.0}
    try:
        kw["diameter"] = float(diameter)
        for opt in parts[3:]:
            key, _, text = opt.partition("=")
            if key not in _OPTIONS or not text:
                raise ParameterError(f"{where}: unknown option {opt!r}; options are "
                                     f"{', '.join(k + '=' for k in _OPTIONS)}")
            name, cast = _OPTIONS[key]
            kw[name] = cast(text)
    except ValueError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    try:
        return Defect(kind=kind, bearing=bearing, **kw)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def format_defect(d: Defect) -> str:
    """The ``fault.additional`` form of a Defect (inverse of parse_defect)."""
    return (f"{d.kind} {d.bearing} {d.diameter!r} depth={d.depth!r} angle={d.start_angle!r} "
            f"mode={d.angle_mode} ball={d.ball_index}")


def load_zone_fraction(defect: Defect, x: float, y: float, clearance: float) -> float:
    """Share of the time a defect spends under load, at a journal rest position (x, y) (m).

    A ball at angle theta is compressed while ``x cos(theta) + y sin(theta) >
    clearance``. An inner-race or ball defect visits every angle (it turns with
    the shaft or the cage), so its share is the load zone's angular extent over
    2 pi; an outer-race defect stays at ``start_angle`` and is loaded all the
    time or never. 0 means the defect can make no impacts at rest load.

    >>> d = Defect("outer", "right", 5e-4, 1e-3, start_angle=0.0)
    >>> load_zone_fraction(d, 0.0, -1e-5, 5e-6)             # 3 o'clock, load at 6 o'clock
    0.0
    >>> round(load_zone_fraction(Defect("inner", "right", 5e-4, 1e-3), 0.0, -1e-5, 5e-6), 4)
    0.3333
    """
    r = math.hypot(x, y)
    if r <= clearance:
        return 0.0
    if defect.kind == "outer":
        return 1.0 if x * math.cos(defect.start_angle) + y * math.sin(defect.start_angle) \
            > clearance else 0.0
    if r <= -clearance:                  # preloaded beyond the journal's offset: all round
        return 1.0
    # r cos(theta - theta_load) > clearance over an arc of 2 acos(clearance / r).
    return math.acos(clearance / r) / math.pi


@dataclass(frozen=True)
class DefectTable:
    """Flat arrays of defect windows for the compiled kernel (one row per defect)."""

    bearing: np.ndarray     # int64, 0 = left, 1 = right
    ball: np.ndarray        # int64, -1 = every ball, else the one ball
    coef_shaft: np.ndarray  # A
    coef_cage: np.ndarray   # B
    offset: np.ndarray      # C (rad)
    coef_ball: np.ndarray   # G
    period: np.ndarray      # P (rad)
    width: np.ndarray       # beta (rad)
    drop: np.ndarray        # u (m)

    def __len__(self) -> int:
        return int(self.bearing.size)

    @property
    def columns(self) -> tuple:
        """The columns ``kernel.advance`` takes, in its order (the offset lives in the phase)."""
        return (self.bearing, self.ball, self.coef_shaft, self.coef_cage, self.coef_ball,
                self.period, self.width, self.drop)

    def phases_at(self, angles) -> np.ndarray:
        """Window phase of each row (rad, in [0, period)) at the kernel's ``angles``.

        ``rho = A Phi + B Phi_c + C`` with the unwrapped angles
        ``Phi = phi + 2 pi n`` and ``Phi_c = phi_c + 2 pi n_c``. The whole turns
        are reduced modulo the period before they are added, so the phase is
        as precise after an hour as after a second; for integer A and B they
        drop out exactly.

        >>> t = DefectTable(*(np.array([v]) for v in (1, 0, 4.3, -4.3, -0.1, 0.0, np.pi, 0.1, 1e-6)))
        >>> p0 = t.phases_at([1.0, 0.5, 0.0, 0.0])[0]
        >>> p1 = t.phases_at([1.0, 0.5, 3.0, 1.0])[0]   # three shaft, one cage turn later
        >>> bool(abs((p1 - p0) - (4.3 * 2 * 2 * np.pi) % np.pi) < 1e-12)
        True
        """
        phi, phic, turns, cage_turns = (float(a) for a in angles[:4])
        out = np.empty(len(self))
        for k in range(len(self)):
            a, b, period = self.coef_shaft[k], self.coef_cage[k], self.period[k]
            # 2 pi (a n + b n_c) mod P, as a fraction of the period.
            whole = math.fmod(2.0 * math.pi / period * (a * turns + b * cage_turns), 1.0)
            rho = a * phi + b * phic + self.offset[k] + whole * period
            out[k] = rho % period
            if out[k] >= period:
                out[k] = 0.0
        return out


def build_table(defects, bearing) -> DefectTable:
    """Kernel table for ``defects`` on bearings of geometry ``bearing`` (BearingParams)."""
    D, d, a = bearing.pitch_diameter, bearing.ball_diameter, bearing.contact_angle
    spin = D / d * (1.0 - d / D * math.cos(a))
    rows = []
    for k, df in enumerate(defects):
        if df.diameter >= d:
            raise ParameterError(
                f"fault.diameter = {df.diameter!r}: must be < bearing.ball_diameter = {d!r} m "
                "(the ball must span the pit)")
        if df.kind == "ball" and df.ball_index >= bearing.ball_count:
            raise ParameterError(
                f"fault.ball_index = {df.ball_index}: must be < bearing.ball_count = "
                f"{bearing.ball_count}")
        beta = window_angle(df.kind, df.diameter, df.angle_mode, D, d, a,
                            bearing.inner_race_diameter)
        u = compression_drop(df.diameter, df.depth, d)
        b = BEARINGS.index(df.bearing)
        if df.kind == "inner":
            rows.append((b, -1, -1.0, 1.0, -df.start_angle, 1.0, 2 * math.pi, beta, u))
        elif df.kind == "outer":
            rows.append((b, -1, 0.0, 1.0, -df.start_angle, 1.0, 2 * math.pi, beta, u))
        else:
            rows.append((b, df.ball_index, spin, -spin, -df.start_angle, 0.0, math.pi, beta, u))
    cols = list(zip(*rows)) if rows else [()] * 9
    ints = {0, 1}
    arrays = [np.asarray(c, dtype=np.int64 if i in ints else np.float64) for i, c in
              enumerate(cols)]
    return DefectTable(*arrays)
