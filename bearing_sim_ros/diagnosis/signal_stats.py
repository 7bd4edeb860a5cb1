"""How a signal looks to anyone who plots it: level, impulsiveness and where its power is.

The figures that issue 40 holds the rig to against real CWRU records, per class
(the median over the records or runs of a class):

* **RMS** of the signal, in g (mean removed);
* **kurtosis**, excess (Fisher: 0 for Gaussian noise);
* **band shares**: the share of the power below 6 kHz in each of 0–0.5, 0.5–1, 1–2,
  2–3, 3–4 and 4–6 kHz, from a Welch PSD (Hann, 4096 samples, half overlap).

Everything is computed at 12 kHz: a record at 48 kHz (CWRU's normal baselines) is
first decimated by 4 with a zero-phase FIR anti-alias filter, as one would to
compare it with the 12 kHz fault records.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SignalStats", "signal_stats", "class_medians", "BANDS", "RATE", "format_table"]

RATE = 12000.0
#: (low, high) Hz of each band whose share of the power is reported.
BANDS = ((0.0, 500.0), (500.0, 1000.0), (1000.0, 2000.0), (2000.0, 3000.0),
         (3000.0, 4000.0), (4000.0, 6000.0))
G = 9.80665


@dataclass(frozen=True)
class SignalStats:
    rms_g: float
    kurtosis: float
    shares: tuple          # per band of BANDS, fractions summing to 1

    def share(self, low: float, high: float) -> float:
        return self.shares[BANDS.index((low, high))]


def _at_rate(x: np.ndarray, fs: float) -> np.ndarray:
    if abs(fs - RATE) < 1e-9:
        return x
    factor = fs / RATE
    if abs(factor - round(factor)) > 1e-9 or round(factor) < 1:
        raise ValueError(f"sample rate {fs:g} Hz: must be a whole multiple of {RATE:g} Hz")
    from scipy import signal

    return signal.decimate(x, int(round(factor)), ftype="fir", zero_phase=True)


def signal_stats(x, sample_rate: float) -> SignalStats:
    """The statistics of one record or run (``x`` in m/s², ``sample_rate`` in Hz)."""
    from scipy import signal, stats

    y = _at_rate(np.asarray(x, dtype=float), float(sample_rate))
    y = y - y.mean()
    f, p = signal.welch(y, RATE, window="hann", nperseg=4096, noverlap=2048, detrend=False)
    shares = []
    for low, high in BANDS:
        last = high if high < RATE / 2 else np.inf
        shares.append(float(p[(f >= low) & (f < last)].sum()))
    total = sum(shares)
    return SignalStats(rms_g=float(np.sqrt(np.mean(y * y)) / G),
                       kurtosis=float(stats.kurtosis(y, fisher=True)),
                       shares=tuple(s / total for s in shares))


def class_medians(items) -> dict[str, SignalStats]:
    """``{class: median SignalStats}`` of ``(class, SignalStats)`` pairs."""
    groups: dict[str, list[SignalStats]] = {}
    for label, st in items:
        groups.setdefault(label, []).append(st)
    return {label: SignalStats(float(np.median([s.rms_g for s in group])),
                               float(np.median([s.kurtosis for s in group])),
                               tuple(float(np.median([s.shares[i] for s in group]))
                                     for i in range(len(BANDS))))
            for label, group in groups.items()}


def format_table(real: dict, rig: dict | None = None) -> str:
    """Per class: RMS, kurtosis and band shares, real beside rig where given."""
    names = " ".join(f"{lo / 1e3:g}-{hi / 1e3:g}k" for lo, hi in BANDS)
    lines = [f"{'class':16} {'RMS g':>13} {'kurtosis':>13}   band shares % ({names})"]
    for label in sorted(real, key=lambda k: (k != "none", k)):
        r, s = real[label], (rig or {}).get(label)

        def pair(a, b, fmt):
            return f"{a:{fmt}} / {b:{fmt}}" if b is not None else f"{a:{fmt}}"
        shares = "  ".join(pair(100 * a, None if s is None else 100 * s.shares[i], "4.1f")
                           for i, a in enumerate(r.shares))
        lines.append(f"{label:16} {pair(r.rms_g, None if s is None else s.rms_g, '5.3f'):>13} "
                     f"{pair(r.kurtosis, None if s is None else s.kurtosis, '5.1f'):>13}   "
                     f"{shares}")
    if rig is not None:
        lines.append("(each cell: real / rig)")
    return "\n".join(lines)
