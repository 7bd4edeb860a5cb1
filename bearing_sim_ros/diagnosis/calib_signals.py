"""What the calibration's steps share: records and rig runs at one rate, spectra, lines."""

from __future__ import annotations

import math

import numpy as np

from ..io.recordings import Recording

__all__ = ["at_rate", "record_overrides", "simulate_like", "OUTER_ANGLES", "SETTLE", "SECONDS"]

OUTER_ANGLES = {"centred": 3 * math.pi / 2, "orthogonal": 0.0, "opposite": math.pi / 2,
                "": 3 * math.pi / 2}
SETTLE, SECONDS = 0.3, 2.0   # s of each simulated run discarded, and kept, per record
IMPACT_THRESHOLD = 6.0   # F4: an impact stands this many times over the envelope's median

def at_rate(x: np.ndarray, fs: float, rate: float) -> np.ndarray:
    """``x`` sampled at ``fs`` brought to ``rate`` Hz (polyphase, zero-phase anti-alias)."""
    from fractions import Fraction

    from scipy import signal

    if abs(fs - rate) < 1e-9:
        return np.asarray(x, dtype=float)
    ratio = Fraction(rate / fs).limit_denominator(1000)
    return signal.resample_poly(np.asarray(x, dtype=float), ratio.numerator, ratio.denominator)


def record_overrides(record: Recording, seed: int = -1) -> dict:
    """The rig's keys that make a run of the record's class at its measured speed."""
    out = {"fault.type": record.fault if record.fault not in ("", "none") else "none",
           "speed.initial": float(record.speed), "installation.seed": int(seed)}
    if out["fault.type"] != "none":
        out["fault.diameter"] = float(record.diameter)
    if out["fault.type"] == "outer":
        out["fault.start_angle"] = OUTER_ANGLES.get(record.position, 3 * math.pi / 2)
    return out


def simulate_like(config, record: Recording, seconds: float = SECONDS, seed: int = -1,
                  extra: dict | None = None) -> np.ndarray:
    """The right bearing's housing accelerometer (y, m/s²) for the record's class."""
    from ..rig.frontend import Rig

    cfg = config.with_overrides({**record_overrides(record, seed), **(extra or {})})
    rig = Rig(cfg)
    out = []
    for _ in range(int(round((seconds + SETTLE) * cfg.sampling.block_rate))):
        block, _ = rig.step(messages=False)
        if block.t0 >= SETTLE - 1e-12:
            out.append(np.array(block["right/accel"][:, 1]))
    return np.concatenate(out)


def _welch(x, fs, resolution):
    from scipy import signal

    n = int(round(fs / resolution))
    return signal.welch(np.asarray(x) - np.mean(x), fs, window="hann", nperseg=n,
                        noverlap=n // 2, detrend=False)


def _band_power(f, p, lo, hi):
    return float(p[(f >= lo) & (f < hi)].sum() * (f[1] - f[0]))


def _line_amplitude(x, fs, freq):
    """Peak amplitude of a line at ``freq`` Hz (Hann, the largest bin within ±1 Hz)."""
    w = np.hanning(x.size)
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    m = np.abs(f - freq) <= max(1.0, 2.0 * fs / x.size)
    return float(spec[m].max()) if m.any() else 0.0
