"""A reference bearing-fault detector: kurtogram band, order-tracked envelope, line evidence.

The logic shared by the ``envelope_detector`` node and ``bearing-sim
benchmark-detector``. No ROS here. It is also the template for a detector of
your own: anything with ``push(t0, samples, angle, speed)`` and
``evaluate() -> Verdict | None`` can be scored by the benchmark.

How it decides, over a sliding window (1 s by default):

1. **Where to listen: a kurtogram.** Impacts ring a structural resonance, and
   where they do the signal is impulsive; elsewhere it is smooth or Gaussian.
   The spectral kurtosis ``SK(f) = <|X(t, f)|^4> / <|X(t, f)|^2>^2 - 2`` of a
   short-time Fourier transform is 0 for Gaussian noise and large where
   impulses are (Antoni, "The spectral kurtosis: a useful tool for
   characterising non-stationary signals", MSSP 2006). :func:`kurtogram`
   evaluates it on a plane of window lengths ``N = 8 ... 1024`` (the frequency
   resolution ``fs/N`` halving at each level, as in the fast kurtogram's
   dyadic tree) and returns the band ``f +- fs/N`` of the largest value. The
   band must lie above 500 Hz (shaft harmonics) and below 0.45 fs, be wide
   enough to keep the sidebands the decision needs, and carry at least
   ``min_band_rms`` (0.02 m/s^2): spectral kurtosis is blind to level, and in a
   noise-free simulation a healthy bearing's faint clearance contacts make
   "impulsive" bands at 1/100 of a fault's level. With no such band the window
   is healthy: there is nothing a sensor could resolve. The most impulsive
   band may hold impacts that are not the bearing's (a machine's stray
   knocks): when it is impulsive but its lines make no case, the next
   distinct bands (up to ``bands``) are judged too, and the one whose lines
   make the strongest case is kept (Smith, Fan, Peng & Randall, "Optimal
   demodulation-band selection for envelope-based diagnostics", MSSP 2016).
2. **Fault or not, and which: lines.** The band-passed signal's envelope is
   resampled onto a uniform shaft-angle grid (order tracking from the joint
   state), so lines sit at fixed orders through run-ups. For each fault family
   the SNR of its lines over the local floor (model.md's recipe: median within
   +-25 Hz, leaving out +-3 Hz) is averaged:
   * outer: BPFO, 2 BPFO, 3 BPFO (a fixed spall: a clean train and its harmonics);
   * inner: BPFI, BPFI +- f_R, 2 BPFI (the spall turns with the shaft);
   * ball: 2 BSF, 2 BSF +- FTF, FTF (the spall's ball goes round with the cage).
   The best family is the verdict if its evidence reaches ``line_threshold``
   (12 dB), else the window is healthy. A healthy bearing always has a BPFO
   line: its stiffness varies as the balls pass (varying compliance). Where
   impacts ring, the kurtogram's band leaves it out, but a healthy window has
   no such band, and then the line and its harmonics reach 15 dB on the noisy
   paper rig and 20 dB on the noise-free one. So the outer family must clear
   ``outer_threshold`` (20 dB) in a band whose spectral kurtosis is at least
   ``outer_min_sk`` (2): compliance makes lines, not impacts. Measured: healthy
   windows with 20 dB of BPFO lines have SK 0.4 at most; outer faults have SK
   4.7 at least (the CWRU-like rig at 400 rad/s), 34 and more on the paper's.
3. **Supporting evidence.** The band's spectral kurtosis and the band-passed
   kurtosis are reported, and raise the confidence, but decide nothing: the
   kurtosis of a large fault falls as its impacts overlap.
4. **Confidence** combines how far the evidence clears the threshold, its
   margin over the next family, and the spectral kurtosis.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy import signal, special, stats

from ..dsp import analysis
from ..physics.kinematics import Frequencies, frequency_ratios

__all__ = ["EnvelopeDetector", "Verdict", "Band", "KINDS", "kurtogram", "kurtogram_bands",
           "spectral_kurtosis"]

KINDS = ("none", "outer", "inner", "ball")


@dataclass(frozen=True)
class Band:
    """A demodulation band chosen by the kurtogram."""

    lo: float           # Hz
    hi: float           # Hz
    kurtosis: float     # spectral kurtosis at its centre (0 for Gaussian noise)
    nperseg: int        # STFT window length that found it


@dataclass(frozen=True)
class Verdict:
    """What the detector says about one window."""

    kind: str                      # none, outer, inner or ball
    confidence: float              # 0..1
    kurtosis: float                # of the band-passed signal (3 for Gaussian)
    scores: dict                   # fault kind -> evidence: mean line SNR of its family (dB)
    snr: dict                      # line name -> SNR (dB) in the order-tracked spectrum
    speed: float                   # mean shaft speed over the window (rad/s)
    t_start: float                 # s, simulation time
    t_end: float
    order_normalised: bool = True
    notes: tuple = field(default_factory=tuple)
    band: tuple = (0.0, 0.0)       # Hz, the demodulation band
    spectral_kurtosis: float = 0.0

    @property
    def faulty(self) -> bool:
        return self.kind != "none"


#: STFT window lengths of the kurtogram (frequency resolution fs/N).
LEVELS = (8, 16, 32, 64, 128, 256, 512, 1024)
#: Candidate bands, most impulsive first, whose level is measured by a real filter.
MAX_CHECKS = 8


def spectral_kurtosis(x: np.ndarray, fs: float, nperseg: int):
    """(frequencies Hz, SK, band RMS) of ``x`` from a Hann STFT of ``nperseg`` samples.

    50 % overlap. The band RMS is that of ``x`` within +-fs/N of each bin, from
    Parseval (in the units of ``x``), to tell an impulsive band from numerical dust.
    """
    win = signal.get_window("hann", nperseg)
    f, _, z = signal.stft(x, fs, window=win, nperseg=nperseg, noverlap=nperseg // 2,
                          boundary=None, padded=False, detrend=False)
    p = np.abs(z) ** 2
    mean = p.mean(axis=1)
    sk = (p * p).mean(axis=1) / np.maximum(mean * mean, 1e-300) - 2.0
    # x's variance per unit of mean |Z|^2 (one-sided, scipy's "spectrum" scaling).
    gain = 2.0 * win.sum() ** 2 / (nperseg * (win * win).sum())
    neighbours = np.convolve(mean, [0.5, 1.0, 0.5], mode="same")
    return f, np.where(mean > 0, sk, 0.0), np.sqrt(gain * neighbours)


def kurtogram(x: np.ndarray, fs: float, *, min_bandwidth: float = 0.0, fmin: float = 500.0,
              fmax: float | None = None, levels=LEVELS, min_rms: float = 0.0) -> Band:
    """The band ``f +- fs/N`` where the spectral kurtosis of ``x`` is largest.

    The first of :func:`kurtogram_bands`, or the fallback ``Band(fmin, fmax, 0.0, 0)``.
    """
    bands = kurtogram_bands(x, fs, min_bandwidth=min_bandwidth, fmin=fmin, fmax=fmax,
                            levels=levels, min_rms=min_rms, count=1)
    fmax = 0.45 * fs if fmax is None else fmax
    return bands[0] if bands else Band(fmin, fmax, 0.0, 0)


def kurtogram_bands(x: np.ndarray, fs: float, *, min_bandwidth: float = 0.0,
                    fmin: float = 500.0, fmax: float | None = None, levels=LEVELS,
                    min_rms: float = 0.0, count: int = 1) -> list[Band]:
    """Up to ``count`` distinct bands, the most impulsive first (largest spectral kurtosis).

    Args:
        x: the signal (1-D).
        fs: its sample rate (Hz).
        min_bandwidth: narrowest band to consider (Hz): it must hold the
            sidebands of the lines to be demodulated.
        fmin, fmax: the band must lie within (Hz; fmax defaults to 0.45 fs).
        levels: STFT window lengths to try.
        min_rms: a band whose band-passed RMS is below this (units of ``x``)
            is passed over: spectral kurtosis is blind to level, and a band of
            numerical dust can be "impulsive".

    Bands that overlap one already taken are passed over. Returns [] when no band
    qualifies.
    """
    fmax = 0.45 * fs if fmax is None else fmax
    candidates = []
    for n in levels:
        half = fs / n
        if n > x.size // 4 or 2 * half < min_bandwidth:
            continue
        f, sk, rms = spectral_kurtosis(x, fs, n)
        # The Parseval estimate errs high next to strong low-frequency content (window
        # leakage), so it only screens; the real filter decides below.
        ok = (f - half >= fmin) & (f + half <= fmax) & (rms >= 0.5 * min_rms)
        candidates += [Band(float(f[i] - half), float(f[i] + half), float(sk[i]), n)
                       for i in np.flatnonzero(ok)]
    candidates.sort(key=lambda b: -b.kurtosis)
    out: list[Band] = []
    checked = 0
    for band in candidates:
        if len(out) >= count or checked >= MAX_CHECKS * count:
            break
        if any(band.lo < b.hi and b.lo < band.hi for b in out):
            continue
        checked += 1
        if min_rms <= 0.0 or np.std(signal.sosfilt(_sos(band.lo, band.hi, fs), x)) >= min_rms:
            out.append(band)
    return out


#: The lines of each fault family, as (name, order of f_R) from the ratios.
def _families(r: Frequencies) -> dict:
    return {
        "outer": [("bpfo", r.bpfo), ("2bpfo", 2 * r.bpfo), ("3bpfo", 3 * r.bpfo)],
        "inner": [("bpfi", r.bpfi), ("bpfi-fr", r.bpfi - 1.0), ("bpfi+fr", r.bpfi + 1.0),
                  ("2bpfi", 2 * r.bpfi)],
        "ball": [("two_bsf", r.two_bsf), ("two_bsf-ftf", r.two_bsf - r.ftf),
                 ("two_bsf+ftf", r.two_bsf + r.ftf), ("ftf", r.ftf)],
    }


class EnvelopeDetector:
    """Sliding-window envelope detector for one accelerometer channel.

    Args:
        ratios: characteristic frequencies divided by f_R (``frequency_ratios``).
        sample_rate: Hz.
        window: analysed span (s).
        line_threshold: a family whose mean line SNR reaches this (dB) is a fault.
        outer_threshold: the same for the outer family, above the healthy
            varying-compliance BPFO line (dB).
        outer_min_sk: and the outer family needs a band at least this impulsive
            (spectral kurtosis): compliance makes lines, not impacts.
        band: a fixed demodulation band (Hz) instead of the kurtogram's.
        min_speed: below this (rad/s) nothing is judged (confidence 0).
        bands: the kurtogram's most impulsive distinct bands to judge, in
            turn, while each is impulsive but makes no case; the strongest
            case decides.
        min_band_rms: the kurtogram passes over quieter bands (m/s^2): about
            a good accelerometer's noise in a band a kilohertz or two wide. A
            noise-free simulation's healthy contact transients (0.001-0.008
            m/s^2 in their band) are below it; the faults here are above 0.2.
    """

    def __init__(self, ratios: Frequencies, sample_rate: float, *, window: float = 1.0,
                 line_threshold: float = 12.0, outer_threshold: float = 20.0,
                 outer_min_sk: float = 2.0, band=None,
                 min_speed: float = 20.0, min_band_rms: float = 0.02, bands: int = 3):
        self.ratios = ratios
        self.fs = float(sample_rate)
        self.window = float(window)
        self.line_threshold = float(line_threshold)
        self.outer_threshold = float(outer_threshold)
        self.outer_min_sk = float(outer_min_sk)
        self.band = band
        self.min_speed = min_speed
        self.min_band_rms = float(min_band_rms)
        self.bands = int(bands)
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
        speed = (theta[-1] - theta[0]) / ((need - 1) / self.fs)     # first to last sample
        if speed < self.min_speed:
            return Verdict("none", 0.0, math.nan, {}, {}, speed, t_start, t_end,
                           notes=("shaft too slow to judge",))
        f_r = speed / (2 * math.pi)
        families = _families(self.ratios)
        top_line = max(order for lines in families.values() for _, order in lines[:3]) * f_r
        if self.band is not None:
            bands = [Band(float(self.band[0]), float(self.band[1]), math.nan, 0)]
        else:
            # Wide enough for the sidebands of the first lines, on both sides of the carrier.
            bands = kurtogram_bands(x, self.fs, min_bandwidth=2.0 * top_line,
                                    min_rms=self.min_band_rms, count=self.bands)
            if not bands:
                return Verdict("none", 1.0, math.nan, {}, {}, speed, t_start, t_end,
                               notes=(f"no band above {self.min_band_rms:g} m/s^2: nothing "
                                      "a sensor could resolve",))
        # The most impulsive band can hold impacts that are not the bearing's (Smith et al.,
        # "Optimal demodulation-band selection for envelope-based diagnostics", MSSP 2016):
        # when it is impulsive (spectral kurtosis outer_min_sk or more) yet its lines make
        # no case, the next bands are judged too, and the strongest case decides. A band
        # that is not impulsive holds no impacts to look past.
        judged = []
        for b in bands:
            judged.append(self._judge(x, theta, b, f_r, families))
            if max(judged[-1][1].values()) >= 0.0 or not b.kurtosis >= self.outer_min_sk:
                break
        band, over, scores, snr, kurt = max(judged, key=lambda j: max(j[1].values()))
        ranked = sorted(over, key=over.get, reverse=True)
        best, second = over[ranked[0]], over[ranked[1]]
        notes = (f"band {band.lo:.0f}-{band.hi:.0f} Hz (spectral kurtosis {band.kurtosis:.1f})",)
        clear = float(special.expit(best / 3.0))     # 1 / (1 + e^(-best/3)), never overflows
        if best < 0.0:
            return Verdict("none", 1.0 - clear, kurt, scores, snr, speed, t_start, t_end,
                           notes=notes, band=(band.lo, band.hi),
                           spectral_kurtosis=band.kurtosis)
        margin = min(max((best - second) / 10.0, 0.0), 1.0)
        impulsive = 1.0 if not math.isfinite(band.kurtosis) else min(band.kurtosis / 3.0, 1.0)
        conf = clear * (0.5 + 0.5 * margin) * (0.5 + 0.5 * impulsive)
        return Verdict(ranked[0], conf, kurt, scores, snr, speed, t_start, t_end, notes=notes,
                       band=(band.lo, band.hi), spectral_kurtosis=band.kurtosis)


    def _judge(self, x, theta, band: Band, f_r: float, families):
        """(band, evidence over threshold, scores, line SNRs, kurtosis) of one band."""
        bp = _bandpass(x, self.fs, band.lo, band.hi)
        kurt = float(stats.kurtosis(bp, fisher=False))
        env = np.abs(signal.hilbert(bp))
        # Order tracking: the envelope on a uniform angle grid with as many points.
        grid = np.linspace(theta[0], theta[-1], theta.size)
        env_theta = np.interp(grid, theta, env)
        spec = _spectrum(env_theta - env_theta.mean(), f_r, theta.size, grid[1] - grid[0])
        snr = {name: analysis.line_snr(spec, order * f_r, tol=1.0)
               for lines in families.values() for name, order in lines}
        scores = {kind: float(np.mean([snr[name] for name, _ in lines]))
                  for kind, lines in families.items()}
        # Evidence over each family's own threshold decides and ranks.
        over = {kind: scores[kind] - (self.outer_threshold if kind == "outer" else
                                      self.line_threshold) for kind in scores}
        if band.kurtosis < self.outer_min_sk:
            # BPFO lines in a band without impulses are the healthy compliance, not a spall.
            over["outer"] = min(over["outer"], -1.0)
        return band, over, scores, snr, kurt


@functools.lru_cache(maxsize=256)
def _sos(lo: float, hi: float, fs: float) -> np.ndarray:
    """4th-order Butterworth band-pass (designs are cached: bands repeat window to window)."""
    return signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")


def _bandpass(x: np.ndarray, fs: float, lo: float, hi: float) -> np.ndarray:
    return signal.sosfiltfilt(_sos(lo, hi, fs), x - x.mean())


def _spectrum(env: np.ndarray, f_r: float, n: int, dtheta: float) -> analysis.Spectrum:
    """Amplitude spectrum over angle, with its axis expressed in Hz at the mean speed."""
    win = np.hanning(n)
    nfft = 4 * n
    amp = np.abs(np.fft.rfft(env * win, n=nfft)) * 2.0 / win.sum()
    orders = np.fft.rfftfreq(nfft, dtheta / (2 * math.pi))     # cycles per revolution
    return analysis.Spectrum(orders * f_r, amp)
