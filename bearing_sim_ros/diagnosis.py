"""A reference bearing-fault detector: envelope analysis, order-normalised.

The logic shared by the ``envelope_detector`` node and ``bearing-sim
benchmark-detector``. No ROS here. It is also the template for a detector of
your own: anything with ``push(t0, samples, angle, speed)`` and
``evaluate() -> Verdict | None`` can be scored by the benchmark.

How it decides, over a sliding window (1 s by default):

1. **Is there a fault?** The kurtosis of the band-passed acceleration (1-20 kHz,
   500 Hz up below 20 kHz sampling, always below Nyquist) is near 3 for a
   healthy bearing: its vibration is smooth, or Gaussian once a sensor's noise
   is on it. Impacts from a spall make it large. At or above
   ``kurtosis_threshold`` (6) the window is faulty. (A noise-free healthy rig
   reaches 5.3 at some speeds: its faint contact transients are spiky.)
2. **Which one?** The envelope is resampled onto a uniform shaft-angle grid
   (order tracking from the joint state), so lines sit at fixed orders even
   while the speed changes. Each fault type is scored by the amplitude of its
   lines relative to the envelope's mean:
   * inner: BPFI and the sidebands BPFI +- f_R (the spall turns with the shaft);
   * outer: BPFO;
   * ball: 2 BSF, its sidebands 2 BSF +- FTF and the FTF line (the spall's ball
     goes round with the cage).

   A healthy bearing always has a BPFO line (varying compliance), which is why
   the line alone is not the evidence: the kurtosis gate comes first.
3. **Confidence** is the product of how clearly the kurtosis clears its
   threshold and the margin of the best score over the second.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy import signal, stats

from . import analysis
from .physics.kinematics import Frequencies, frequency_ratios

__all__ = ["EnvelopeDetector", "Verdict", "KINDS"]

KINDS = ("none", "outer", "inner", "ball")


@dataclass(frozen=True)
class Verdict:
    """What the detector says about one window."""

    kind: str                      # none, outer, inner or ball
    confidence: float              # 0..1
    kurtosis: float
    scores: dict                   # fault kind -> line score (relative to the envelope mean)
    snr: dict                      # line name -> SNR (dB) in the order-normalised spectrum
    speed: float                   # mean shaft speed over the window (rad/s)
    t_start: float                 # s, simulation time
    t_end: float
    order_normalised: bool = True
    notes: tuple = field(default_factory=tuple)

    @property
    def faulty(self) -> bool:
        return self.kind != "none"


class EnvelopeDetector:
    """Sliding-window envelope detector for one accelerometer channel.

    Args:
        ratios: characteristic frequencies divided by f_R (``frequency_ratios``).
        sample_rate: Hz.
        window: analysed span (s).
        kurtosis_threshold: a window at or above this is faulty.
        band: envelope band (Hz); default 1-20 kHz (500 Hz up below 20 kHz sampling).
        min_speed: below this (rad/s) nothing is judged.
    """

    def __init__(self, ratios: Frequencies, sample_rate: float, *, window: float = 1.0,
                 kurtosis_threshold: float = 6.0, band=None, min_speed: float = 20.0):
        self.ratios = ratios
        self.fs = float(sample_rate)
        self.window = float(window)
        self.kurtosis_threshold = float(kurtosis_threshold)
        lo = 1000.0 if self.fs >= 20000 else 500.0
        self.band = band or (lo, min(20000.0, 0.45 * self.fs))
        self.min_speed = min_speed
        self._blocks: deque = deque()
        self._samples = 0

    @classmethod
    def for_bearing(cls, pitch_diameter, ball_diameter, ball_count, contact_angle,
                    sample_rate, **kw) -> "EnvelopeDetector":
        return cls(frequency_ratios(pitch_diameter, ball_diameter, ball_count, contact_angle),
                   sample_rate, **kw)

    def set_ratios(self, ratios: Frequencies) -> None:
        self.ratios = ratios

    def reset(self) -> None:
        self._blocks.clear()
        self._samples = 0

    def push(self, t0: float, samples: np.ndarray, angle: float, speed: float) -> None:
        """Add one block: its first sample's time (s), samples (1-D, m/s^2), and the shaft
        angle (rad, unwrapped) and speed (rad/s) at its first sample.

        A gap in time (a lost block) restarts the window.
        """
        samples = np.asarray(samples, dtype=float)
        if self._blocks:
            last_t0, last, _, _ = self._blocks[-1]
            if abs(t0 - (last_t0 + last.size / self.fs)) > 0.5 / self.fs:
                self.reset()
        self._blocks.append((float(t0), samples, float(angle), float(speed)))
        self._samples += samples.size
        need = int(round(self.window * self.fs))
        while self._blocks and self._samples - self._blocks[0][1].size >= need:
            self._samples -= self._blocks.popleft()[1].size

    @property
    def ready(self) -> bool:
        return self._samples >= int(round(self.window * self.fs))

    def _angles(self) -> np.ndarray:
        """Shaft angle at every sample: linear in time between block starts."""
        t0s = np.array([b[0] for b in self._blocks])
        angles = np.array([b[2] for b in self._blocks])
        n_last = self._blocks[-1][1].size
        t_end = t0s[-1] + n_last / self.fs
        angle_end = angles[-1] + self._blocks[-1][3] * n_last / self.fs
        knots_t = np.append(t0s, t_end)
        knots_a = np.append(angles, angle_end)
        t = t0s[0] + np.arange(self._samples) / self.fs
        return np.interp(t, knots_t, knots_a)

    def evaluate(self) -> Verdict | None:
        """The verdict on the last ``window`` seconds, or None before there is enough data."""
        if not self.ready:
            return None
        need = int(round(self.window * self.fs))
        x = np.concatenate([b[1] for b in self._blocks])
        theta = self._angles()
        x, theta = x[-need:], theta[-need:]
        t_end = self._blocks[-1][0] + self._blocks[-1][1].size / self.fs
        t_start = t_end - need / self.fs
        speed = (theta[-1] - theta[0]) / (need / self.fs)
        if speed < self.min_speed:
            return Verdict("none", 0.0, math.nan, {}, {}, speed, t_start, t_end,
                           notes=("shaft too slow to judge",))
        band = self.band
        bp = _bandpass(x, self.fs, *band)
        kurt = float(stats.kurtosis(bp, fisher=False))
        env = np.abs(signal.hilbert(bp))
        # Order tracking: the envelope on a uniform angle grid with as many points.
        grid = np.linspace(theta[0], theta[-1], theta.size)
        env_theta = np.interp(grid, theta, env)
        spec = _spectrum(env_theta - env_theta.mean(), speed / (2 * math.pi), theta.size,
                         grid[1] - grid[0])
        m = float(env.mean()) or 1e-300
        f_r = speed / (2 * math.pi)
        r = self.ratios

        def a(order):
            return analysis.line_amplitude(spec, order * f_r) / m

        scores = {
            "inner": a(r.bpfi) + 0.5 * (a(r.bpfi - 1.0) + a(r.bpfi + 1.0)),
            "outer": a(r.bpfo),
            "ball": a(r.two_bsf) + 0.5 * (a(r.two_bsf - r.ftf) + a(r.two_bsf + r.ftf)) + a(r.ftf),
        }
        snr = {name: analysis.line_snr(spec, order * f_r) for name, order in
               (("bpfo", r.bpfo), ("bpfi", r.bpfi), ("two_bsf", r.two_bsf), ("ftf", r.ftf))}
        ranked = sorted(scores, key=scores.get, reverse=True)
        gate = min(max((kurt - self.kurtosis_threshold) / self.kurtosis_threshold + 0.5, 0.0),
                   1.0)
        if kurt < self.kurtosis_threshold:
            conf = min(max((self.kurtosis_threshold - kurt) / (self.kurtosis_threshold - 3.0),
                           0.0), 1.0)
            return Verdict("none", conf, kurt, scores, snr, speed, t_start, t_end,
                           notes=(f"band {band[0]:g}-{band[1]:g} Hz",))
        best, second = scores[ranked[0]], scores[ranked[1]]
        margin = 1.0 - second / best if best > 0 else 0.0
        return Verdict(ranked[0], gate * margin, kurt, scores, snr, speed, t_start, t_end,
                       notes=(f"band {band[0]:g}-{band[1]:g} Hz",))


def _bandpass(x: np.ndarray, fs: float, lo: float, hi: float) -> np.ndarray:
    sos = signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x - x.mean())


def _spectrum(env: np.ndarray, f_r: float, n: int, dtheta: float) -> analysis.Spectrum:
    """Amplitude spectrum over angle, with its axis expressed in Hz at the mean speed."""
    win = np.hanning(n)
    nfft = 8 * n
    amp = np.abs(np.fft.rfft(env * win, n=nfft)) * 2.0 / win.sum()
    orders = np.fft.rfftfreq(nfft, dtheta / (2 * math.pi))     # cycles per revolution
    return analysis.Spectrum(orders * f_r, amp)
