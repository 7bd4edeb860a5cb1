"""Envelope analysis of bearing vibration, the recipe of docs/model.md.

Band-pass (4th-order Butterworth, zero phase), take the Hilbert envelope,
remove its mean, apply a Hann window, zero-pad x8 and take the FFT. A line's
amplitude is the maximum within +-2 Hz of its frequency; its SNR is measured
against the median within +-25 Hz, leaving out +-3 Hz.

Shared by the tests, the CLI plot, the rerun dashboard and the reference
diagnosis node.

>>> fs = 20000
>>> t = np.arange(fs) / fs
>>> x = (1 + np.cos(2 * np.pi * 100 * t)) * np.sin(2 * np.pi * 3000 * t)
>>> spec = envelope_spectrum(x, fs)
>>> round(line_frequency(spec, 100.0), 1)
100.0
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = ["Spectrum", "envelope", "envelope_spectrum", "line_amplitude", "line_frequency",
           "line_snr", "autocorrelation_period", "impact_modulation", "Modulation",
           "DEFAULT_BAND"]

DEFAULT_BAND = (1000.0, 20000.0)


@dataclass(frozen=True)
class Spectrum:
    """A one-sided amplitude spectrum."""

    freqs: np.ndarray      # Hz
    amplitude: np.ndarray  # units of the input

    def window(self, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
        """(freqs, amplitude) with lo <= f <= hi (``freqs`` ascend, so two binary searches)."""
        i = int(np.searchsorted(self.freqs, lo, side="left"))
        j = int(np.searchsorted(self.freqs, hi, side="right"))
        return self.freqs[i:j], self.amplitude[i:j]


def _band(fs: float, band) -> tuple[float, float]:
    lo, hi = band
    hi = min(hi, 0.45 * fs)   # keep the upper edge below Nyquist at low sample rates
    if not 0 < lo < hi:
        raise ValueError(f"band {band!r} Hz is empty at fs = {fs:g} Hz")
    return lo, hi


@functools.lru_cache(maxsize=32)
def _bandpass(order: int, lo: float, hi: float, fs: float) -> np.ndarray:
    # Designing the filter takes about as long as running it over a second at 48 kHz,
    # and a dashboard or a detector asks for the same one every time.
    return signal.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")


@functools.lru_cache(maxsize=32)
def _hann(n: int) -> np.ndarray:
    win = np.hanning(n)
    win.flags.writeable = False
    return win


def envelope(x: np.ndarray, fs: float, band=DEFAULT_BAND, order: int = 4) -> np.ndarray:
    """Hilbert envelope (the analytic signal's magnitude) of ``x`` band-passed to ``band``
    (Hz), mean NOT removed."""
    x = np.asarray(x, dtype=float)
    lo, hi = _band(fs, band)
    sos = _bandpass(int(order), float(lo), float(hi), float(fs)).copy()  # scipy wants it writable
    filtered = signal.sosfiltfilt(sos, x - x.mean())
    return np.abs(signal.hilbert(filtered))


def envelope_spectrum(x: np.ndarray, fs: float, band=DEFAULT_BAND, pad: int = 8) -> Spectrum:
    """Amplitude spectrum of the mean-removed envelope, Hann window, zero-padded ``pad`` times."""
    env = envelope(x, fs, band)
    env = env - env.mean()
    win = _hann(env.size)
    nfft = pad * env.size
    amp = np.abs(np.fft.rfft(env * win, n=nfft)) * 2.0 / win.sum()
    return Spectrum(np.fft.rfftfreq(nfft, 1.0 / fs), amp)


def line_amplitude(spec: Spectrum, f0: float, tol: float = 2.0) -> float:
    """Largest amplitude within ``tol`` Hz of ``f0``."""
    _, a = spec.window(f0 - tol, f0 + tol)
    return float(a.max()) if a.size else 0.0


def line_frequency(spec: Spectrum, f0: float, tol: float = 2.0) -> float:
    """Frequency (Hz) of the largest bin within ``tol`` Hz of ``f0``."""
    f, a = spec.window(f0 - tol, f0 + tol)
    return float(f[np.argmax(a)])


def line_snr(spec: Spectrum, f0: float, tol: float = 2.0, half_width: float = 25.0,
             exclude: float = 3.0) -> float:
    """Line amplitude at ``f0`` over the local median floor, in dB."""
    f, a = spec.window(f0 - half_width, f0 + half_width)
    floor = np.median(a[np.abs(f - f0) > exclude])
    # A spectrum too coarse to have a bin within tol (a short window) has no line there.
    line = line_amplitude(spec, f0, tol)
    return float(20.0 * math.log10(max(line, 1e-300) / max(floor, 1e-300)))


def _peak_near(r: np.ndarray, centre: float, half: float) -> float | None:
    """Sub-sample lag of the maximum of ``r`` within ``centre +- half`` (parabolic fit)."""
    lo = max(int(math.floor(centre - half)), 1)
    hi = min(int(math.ceil(centre + half)), r.size - 2)
    if hi <= lo:
        return None
    k = lo + int(np.argmax(r[lo:hi + 1]))
    a, b, c = r[k - 1], r[k], r[k + 1]
    den = a - 2 * b + c
    return k + (0.5 * (a - c) / den if den != 0 else 0.0)


def autocorrelation_period(env: np.ndarray, fs: float, min_period: float = 5e-4,
                           max_period: float | None = None, prominence: float = 0.03) -> float:
    """Repetition period (s) of an envelope from its autocorrelation.

    The first autocorrelation peak beyond ``min_period`` that stands out by
    ``prominence`` (of the zero-lag value) gives a first estimate. An impact
    train whose amplitude is modulated (load zone, shaft rate) has its
    strongest peaks at multiples of the impact period, so the largest peak is
    the wrong choice. The peaks at the multiples over a quarter of the record
    are then fitted through the origin, which makes the estimate far finer
    than one sample.
    """
    e = np.asarray(env, float) - np.mean(env)
    n = e.size
    spec = np.fft.rfft(e, n=2 * n)
    r = np.fft.irfft(spec * np.conj(spec))[:n]
    r /= r[0]
    lo = int(min_period * fs)
    hi = int((max_period or n / (4 * fs)) * fs)
    seg = r[lo:hi]
    if seg.size < 3:
        raise ValueError("record too short for the period search")
    peaks, _ = signal.find_peaks(seg, prominence=prominence)
    if not peaks.size:
        raise ValueError(f"no autocorrelation peak with prominence >= {prominence}")
    lags = np.array([_peak_near(r, lo + k, 2) for k in peaks])
    period = lags[0]
    # Some multiples have no peak (impacts either side of the unloaded arc never
    # correlate), so fit only the prominent peaks, each at its nearest multiple,
    # refining the period as longer lags come in.
    mults, used = [], []
    for lag in lags:
        m = max(1, int(round(lag / period)))
        if abs(lag - m * period) < 0.1 * period:
            mults.append(m)
            used.append(lag)
            ma, la = np.asarray(mults, float), np.asarray(used)
            period = float(np.dot(ma, la) / np.dot(ma, ma))
    return period / fs


@dataclass(frozen=True)
class Modulation:
    """Amplitude modulation of an impact train."""

    frequency: float   # Hz, dominant frequency of the impact amplitudes
    depth: float       # (max - min) / (max + min) of phase-binned amplitudes, 0..1
    impacts: int       # number of impacts analysed


def impact_modulation(env: np.ndarray, fs: float, impact_period: float,
                      fmin: float = 1.0, bins: int = 8) -> Modulation:
    """How the impact amplitudes of an envelope vary in time.

    Impacts are the envelope peaks at least 0.7 impact periods apart. The
    modulation frequency is the peak of the spectrum of the amplitude series
    (interpolated to a uniform grid at the impact rate); the depth compares
    the mean amplitude in ``bins`` phase bins of that frequency.
    """
    env = np.asarray(env, float)
    peaks, _ = signal.find_peaks(env, distance=max(1, int(0.7 * impact_period * fs)))
    if peaks.size < 16:
        raise ValueError(f"only {peaks.size} impacts found")
    t = peaks / fs
    amp = env[peaks]
    grid = np.arange(t[0], t[-1], impact_period)
    series = np.interp(grid, t, amp)
    series = (series - series.mean()) * np.hanning(series.size)
    nfft = 16 * series.size
    a = np.abs(np.fft.rfft(series, n=nfft))
    f = np.fft.rfftfreq(nfft, impact_period)
    sel = f >= fmin
    f_mod = float(f[sel][np.argmax(a[sel])])
    phase = np.mod(t * f_mod, 1.0)
    idx = np.minimum((phase * bins).astype(int), bins - 1)
    means = np.array([amp[idx == k].mean() if np.any(idx == k) else np.nan
                      for k in range(bins)])
    means = means[np.isfinite(means)]
    depth = float((means.max() - means.min()) / (means.max() + means.min()))
    return Modulation(f_mod, depth, int(peaks.size))
