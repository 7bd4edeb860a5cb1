"""The three diagnostic methods of Smith & Randall's CWRU benchmark, and their Y/P/N grade.

Smith & Randall ("Rolling element bearing diagnostics using the Case Western
Reserve University data: a benchmark study", MSSP 64-65, 2015) ran every record
through three methods of increasing effort and graded each by eye: Y, clearly
diagnosable (the fault's lines stand out, with harmonics or sidebands); P,
partially (a line is there but not convincingly); N, not at all. Here:

1. **Method 1: envelope of the raw signal.** The squared envelope spectrum
   (SES) of the whole signal, nothing removed: ``|x + i H(x)|^2``, its mean
   taken off, Hann window, FFT.
2. **Method 2: discrete parts removed first.** Cepstral pre-whitening
   (Sawalhi & Randall 2011; Randall & Antoni 2011, section 4.3): set the
   amplitude spectrum to one, keep the phase, so shaft and motor lines and the
   path's colouring all flatten, and impulses stand out. Then the SES.
3. **Method 3: in the kurtogram's band.** The band where the spectral kurtosis
   is largest (``diagnosis.kurtogram``), band-passed, then the SES.

The grade reads the SES at the fault's own frequencies, as a person would:
the SNR of each line over the local floor (the project's recipe: the peak
within ``tol`` of the line over the median within +-25 Hz, leaving out +-3 Hz).

- the **fundamental**: BPFO, BPFI, or 2 BSF for a ball spall (it strikes the
  inner and outer race once each per spin);
- the **supporting lines**: its second and third harmonics, and the
  sidebands that say which fault it is: BPFI +- f_R (the spall turns with the
  shaft through the load zone) and 2 BSF +- FTF (the ball goes round with the
  cage).

Y: the fundamental at ``Y_FUNDAMENTAL`` dB or more and at least one supporting
line at ``SUPPORT`` dB or more. P: not Y, but the fundamental or any of its
harmonics at ``P_LINE`` dB or more. N: neither. On a spectrum of Gaussian noise
alone, a line's SNR so measured has a median of 4.2 dB, and exceeds 8.1 dB in
5 % of lines and 10.5 dB in 0.1 % (``test_diagnosability.py`` measures it);
a grade reads up to nine lines (three methods, the fundamental and two
harmonics), so P starts at 10 dB, where noise alone gives it to about one case
in fifty, and Y asks for two lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ...dsp import analysis
from ..detector import kurtogram
from ...physics.kinematics import Frequencies

__all__ = ["METHODS", "squared_envelope_spectrum", "prewhiten", "method_spectrum", "lines",
           "grade", "Grade", "Y_FUNDAMENTAL", "SUPPORT", "P_LINE", "FAMILIES"]

METHODS = (1, 2, 3)
#: dB: the fundamental of a Y grade, a supporting line, and any line of a P grade.
Y_FUNDAMENTAL = 10.0
SUPPORT = 7.0
P_LINE = 10.0
#: Hz: a line is looked for within this of where theory puts it.
TOL = 1.0
FAMILIES = ("outer", "inner", "ball")


def squared_envelope_spectrum(x: np.ndarray, fs: float, pad: int = 4) -> analysis.Spectrum:
    """Amplitude spectrum of the squared envelope of ``x`` (mean removed, Hann, zero-padded)."""
    x = np.asarray(x, dtype=float)
    env = np.abs(signal.hilbert(x - x.mean())) ** 2
    env -= env.mean()
    win = np.hanning(env.size)
    nfft = pad * env.size
    amp = np.abs(np.fft.rfft(env * win, n=nfft)) * 2.0 / win.sum()
    return analysis.Spectrum(np.fft.rfftfreq(nfft, 1.0 / fs), amp)


def prewhiten(x: np.ndarray) -> np.ndarray:
    """Cepstral pre-whitening: the signal with a flat amplitude spectrum and its own phase."""
    x = np.asarray(x, dtype=float)
    spec = np.fft.rfft(x - x.mean())
    mag = np.abs(spec)
    spec = np.where(mag > 0, spec / np.maximum(mag, 1e-300), 0.0)
    return np.fft.irfft(spec, n=x.size)


def method_spectrum(method: int, x: np.ndarray, fs: float, freqs: Frequencies):
    """(SES, band) of ``x`` by method 1, 2 or 3 (band in Hz, or None for the whole signal)."""
    if method == 1:
        return squared_envelope_spectrum(x, fs), None
    if method == 2:
        return squared_envelope_spectrum(prewhiten(x), fs), None
    if method == 3:
        # Wide enough to keep the first lines' sidebands on both sides of the carrier.
        top = max(3 * freqs.bpfi, 3 * freqs.two_bsf, 3 * freqs.bpfo)
        band = kurtogram(np.asarray(x, float), fs, min_bandwidth=min(2.0 * top, 0.2 * fs))
        sos = signal.butter(4, [band.lo, band.hi], btype="bandpass", fs=fs, output="sos")
        return squared_envelope_spectrum(signal.sosfiltfilt(sos, x - np.mean(x)), fs), \
            (band.lo, band.hi)
    raise ValueError(f"method {method!r}: one of 1, 2, 3")


def lines(family: str, f: Frequencies) -> tuple[float, list[float], list[float]]:
    """(fundamental, its harmonics, its sidebands) of a fault family, in Hz."""
    if family == "outer":
        f0, sides = f.bpfo, []
    elif family == "inner":
        f0, sides = f.bpfi, [f.bpfi - f.shaft, f.bpfi + f.shaft]
    elif family == "ball":
        f0, sides = f.two_bsf, [f.two_bsf - f.ftf, f.two_bsf + f.ftf]
    else:
        raise ValueError(f"family {family!r}: one of {', '.join(FAMILIES)}")
    return f0, [2 * f0, 3 * f0], sides


@dataclass(frozen=True)
class Grade:
    """One family graded in one spectrum."""

    grade: str                 # Y, P or N
    fundamental: float         # dB, SNR of the fundamental
    support: float             # dB, the best supporting line
    best_harmonic: float       # dB, the best of the fundamental and its harmonics


def grade(spec: analysis.Spectrum, family: str, f: Frequencies) -> Grade:
    """Y, P or N for ``family``'s lines in ``spec`` (see the module docstring)."""
    f0, harmonics, sides = lines(family, f)
    nyquist = spec.freqs[-1]

    def snr(freq):
        if freq + 25.0 > nyquist:
            return -math.inf
        return analysis.line_snr(spec, freq, tol=TOL)

    fund = snr(f0)
    harm = [snr(h) for h in harmonics]
    support = max(harm + [snr(s) for s in sides])
    best = max([fund] + harm)
    if fund >= Y_FUNDAMENTAL and support >= SUPPORT:
        g = "Y"
    elif best >= P_LINE:
        g = "P"
    else:
        g = "N"
    return Grade(g, fund, support, best)
