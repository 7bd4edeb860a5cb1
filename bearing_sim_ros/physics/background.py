"""Machine background: what a housing accelerometer reads that no bearing makes.

A rig's bearing signal arrives mixed with everything else the machine does
(Randall & Antoni, "Rolling element bearing diagnostics - a tutorial", MSSP 25,
2011, section 3.1: the bearing's random, cyclostationary part sits under
deterministic lines from the shaft, gears and motor, and must be separated
from them). All of it is off (every level 0) in the paper and clean presets.

- **Shaft harmonics** (m/s^2 at ``reference_speed``, scaled with the square of
  the speed, as a force that turns with the shaft): unbalance at 1x,
  misalignment at 2x, and looseness, whose rattling clips the response and
  spreads it over many harmonics of f_R (``looseness_harmonics`` of them, the
  k-th at ``looseness_level / k``), with a subharmonic at 1/2x when it is
  severe (``looseness_subharmonic``; Randall, "Vibration-based condition
  monitoring", Wiley 2011, section 2.2.2). Each line's phase is drawn once
  from the background's seed. The lines follow the shaft angle, so they stay
  at their orders through a speed ramp.
- **The motor's electromagnetic lines** (m/s^2): twice the line frequency,
  from the magnetic pull that pulses with the supply, and rotor-slot passing
  at ``slot_count`` f_R with sidebands at +-2 f_line (Randall 2011, section
  2.2.3; a CWRU-type induction motor).
- **Broadband noise that is not white**: a random force (N) on the housing,
  white in force, so what the sensor reads is shaped by the housing's modes
  (the transmission path) exactly where bearing impacts ring.
- **Occasional non-bearing impacts**: a Poisson stream of force impulses (N)
  at ``impact_rate`` per second, amplitudes exponential with mean
  ``impact_force``, through the same modes; they are impulsive but not
  periodic, so they raise the kurtosis without a bearing line.

The forces need the transmission path (``path.enabled``); the lines are added
at the sensor. Each random part draws from its own stream, sample by sample,
so a run does not depend on its blocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Validated, spec

__all__ = ["BackgroundParams", "Background"]


@dataclass(frozen=True)
class BackgroundParams(Validated):
    """Machine background at the accelerometers (every level 0 = off)."""

    GROUP = "background"
    reference_speed: float = spec(188.5, "rad/s", "speed at which the shaft-harmonic levels "
                                  "hold (they scale with speed squared)", gt=0, le=5000)
    unbalance_level: float = spec(0.0, "m/s^2", "1x line amplitude at reference_speed",
                                  ge=0, le=1e4)
    misalignment_level: float = spec(0.0, "m/s^2", "2x line amplitude at reference_speed",
                                     ge=0, le=1e4)
    looseness_level: float = spec(0.0, "m/s^2", "looseness: the k-th harmonic of f_R has "
                                  "this over k, at reference_speed", ge=0, le=1e4)
    looseness_harmonics: int = spec(10, "", "harmonics of f_R that looseness spreads over",
                                    ge=1, le=100)
    looseness_subharmonic: float = spec(0.0, "m/s^2", "1/2x line amplitude (severe "
                                        "looseness) at reference_speed", ge=0, le=1e4)
    line_frequency: float = spec(60.0, "Hz", "supply frequency of the motor", gt=0, le=1000)
    electrical_level: float = spec(0.0, "m/s^2", "line at twice the supply frequency",
                                   ge=0, le=1e4)
    slot_count: int = spec(28, "", "rotor slots: slot passing at this many times f_R",
                           ge=1, le=500)
    slot_level: float = spec(0.0, "m/s^2", "slot-passing line amplitude", ge=0, le=1e4)
    slot_sideband_level: float = spec(0.0, "m/s^2", "each sideband at +-2 f_line of slot "
                                      "passing", ge=0, le=1e4)
    random_force_stddev: float = spec(0.0, "N", "white random force on the housing (its "
                                      "modes colour it; needs path.enabled)", ge=0, le=1e5)
    impact_rate: float = spec(0.0, "1/s", "mean rate of non-bearing impacts (Poisson; needs "
                              "path.enabled)", ge=0, le=1e4)
    impact_force: float = spec(0.0, "N", "mean impulse force of a non-bearing impact over one "
                               "simulated sample (exponential)", ge=0, le=1e6)
    seed: int = spec(0, "", "random seed of the line phases, the random force and the impacts",
                     ge=0, le=2**63 - 1)

    @property
    def has_lines(self) -> bool:
        return any(v > 0 for v in (self.unbalance_level, self.misalignment_level,
                                   self.looseness_level, self.looseness_subharmonic,
                                   self.electrical_level, self.slot_level,
                                   self.slot_sideband_level))

    @property
    def has_forces(self) -> bool:
        return self.random_force_stddev > 0 or (self.impact_rate > 0 and self.impact_force > 0)

    def shaft_lines(self) -> list[tuple[float, float]]:
        """(order of f_R, amplitude m/s^2 at reference_speed) of each shaft-locked line."""
        lines = [(1.0, self.unbalance_level), (2.0, self.misalignment_level),
                 (0.5, self.looseness_subharmonic)]
        lines += [(float(k), self.looseness_level / k)
                  for k in range(1, self.looseness_harmonics + 1)]
        return [(order, level) for order, level in lines if level > 0]


class Background:
    """Background lines (m/s^2) and housing forces (N) for one bearing's sensor, block by block.

    Args:
        params: the background parameters.
        rate: the simulated sample rate (Hz).
        channels: 2 (x, y); each line has its own phase on each axis.
        seed_key: distinguishes the bearings (0 left, 1 right), so their
            backgrounds are independent.
    """

    def __init__(self, params: BackgroundParams, rate: float, seed_key: int):
        self.params = params
        self.rate = float(rate)
        phases, force, impacts = (np.random.default_rng(s) for s in np.random.SeedSequence(
            params.seed, spawn_key=(seed_key,)).spawn(3))
        self._shaft = [(order, level, phases.uniform(0, 2 * math.pi, 2))
                       for order, level in params.shaft_lines()]
        f = params.line_frequency
        self._timed = [(2.0 * f, params.electrical_level, phases.uniform(0, 2 * math.pi, 2))]
        self._slots = [(side, level, phases.uniform(0, 2 * math.pi, 2)) for side, level in
                       ((0.0, params.slot_level), (-2.0 * f, params.slot_sideband_level),
                        (2.0 * f, params.slot_sideband_level))]
        self._force_rng = force
        self._impact_rng = impacts

    def lines(self, start: int, shaft_angle: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """The lines (n, 2) in m/s^2 over samples ``start ...`` of the simulated rate.

        ``shaft_angle`` is unwrapped (rad) and ``speed`` in rad/s, per sample.
        """
        p = self.params
        n = shaft_angle.size
        out = np.zeros((n, 2))
        scale = (speed / p.reference_speed) ** 2
        for order, level, phase in self._shaft:
            out += (level * scale)[:, None] * np.cos(order * shaft_angle[:, None] + phase)
        if p.electrical_level > 0 or p.slot_level > 0 or p.slot_sideband_level > 0:
            # Time from the whole sample index, reduced per line, so a long run keeps its
            # phase to the last bit whatever its blocks.
            k = np.arange(start, start + n, dtype=np.float64)
            for freq, level, phase in self._timed:
                if level > 0:
                    cycles = np.fmod(k * (freq / self.rate), 1.0)
                    out += level * np.cos(2 * math.pi * cycles[:, None] + phase)
            for side, level, phase in self._slots:
                if level > 0:
                    cycles = np.fmod(k * (side / self.rate), 1.0)
                    arg = p.slot_count * shaft_angle + 2 * math.pi * cycles
                    out += level * np.cos(arg[:, None] + phase)
        return out

    def forces(self, n: int) -> np.ndarray:
        """Housing force (n, 2) in N: the random force plus the impacts, for ``n`` samples."""
        p = self.params
        out = np.zeros((n, 2))
        if p.random_force_stddev > 0:
            out += p.random_force_stddev * self._force_rng.standard_normal((n, 2))
        if p.impact_rate > 0 and p.impact_force > 0:
            # One Bernoulli draw, one amplitude and one direction per sample: the stream
            # is consumed sample by sample, whatever the blocks.
            u = self._impact_rng.random((n, 3))
            hit = u[:, 0] < p.impact_rate / self.rate
            if hit.any():
                size = -p.impact_force * np.log1p(-u[hit, 1])
                angle = 2 * math.pi * u[hit, 2]
                out[hit, 0] += size * np.cos(angle)
                out[hit, 1] += size * np.sin(angle)
        return out
