"""The realistic rig calibrated against real recordings: ``bearing-sim calibrate``.

Model updating by documented procedures, each value from the records that
measure it and kept inside its parameter's physical range (the config's own
checks; a value outside is refused, never clipped silently):

*From the healthy records* (fault ``none``), the machine's background:

B1. **Shaft and motor lines.** Hann-windowed spectrum of the whole record; the
    amplitude at 1× and 2× the shaft frequency (unbalance, misalignment), the
    median of ``k·a_k`` over the harmonics 3…``looseness_harmonics`` (looseness,
    whose k-th line the rig makes at level/k), twice the supply frequency
    (electrical) and slot passing. Shaft lines are scaled to
    ``background.reference_speed`` by speed², as the rig scales them. A
    looseness harmonic within 2 Hz of a multiple of the supply frequency is
    left out (the two cannot be told apart); 1× and 2× are always read, so
    where one sits on a supply line (2× of 1797 rpm is 59.9 Hz) its value is
    an upper bound.
B2. **Sensor noise.** Only from a record sampled at twice the rig's rate or
    more: the median PSD in 60–75 % of its Nyquist band (above every housing
    mode, below a DAQ's anti-alias corner) is the accelerometer's white floor;
    ``sensor.noise_stddev`` is the standard deviation that floor is at the
    rig's simulated rate. (Above the modes the housing passes a white force at
    the sum of the mode gains, so a loud random force reads as sensor noise
    here: an upper bound.)
B3. **Running noise.** The PSD from 20 Hz to 1 kHz, line bins left out, less
    the sensor floor, fitted in log by the running noise's own spectrum (flat,
    then −20 dB a decade above the corner): the corner (30 Hz to 1 kHz, the
    band fitted), and the RMS that gives the band's measured power.
B4. **Random force on the housing.** The power in the housing modes' band
    (from the lowest mode's lower to the highest's upper half-power edge,
    widened by two bandwidths), less the sensor floor and the running noise's
    tail there, over the power the rig's path makes there for a 1 N random
    force (simulated at the record's speed).

*From the fault records*, the housing and the impacts:

F1. **Housing modes.** Each record's Welch PSD (20 Hz resolution) from 800 Hz
    to 0.4× the rig's rate (the DAQ's anti-alias band), normalised to its own
    power there; the median over the records; the three highest peaks at
    least 300 Hz apart: their frequencies, and their damping from the
    half-power bandwidth of the (unsmoothed) median, ``ζ = Δf / 2f``.
F2. **Impact strength (mode gains).** Every fault record's class (type, size,
    position) is simulated at its measured speed on the typical installation;
    each mode's gain is scaled by the median over the records of the real over
    the rig's RMS in the mode's half-power band. The impact force itself is
    the rig's physics (Hertz contact, the defect's geometry), so this sets the
    inverse modal mass that carries it to the sensor; B4 follows the gains.
    Three rounds (the modes' bands overlap).
F3. **Installation spread.** CWRU fitted a new bearing for each fault and
    size, so the records of different classes are different installations.
    The spread of the per-record mode frequencies (the peak nearest each mode)
    and of the per-class gain ratios of F2 (each relative to the median of its
    fault type, so that what the rig's fault physics gets wrong for a type is
    not counted as spread) set
    ``installation.mode_frequency_spread`` (half-width of the uniform factor)
    and ``installation.mode_gain_spread`` (the log-uniform factor's largest),
    from their standard deviations (uniform: σ = half-width/√3).

F4. **The ball spall's contact.** A ball spall strikes only while it lies on
    the rolling track (``physics/intermittency.py``). In each ball record, the
    envelope of the mode band (1 kHz to 0.4× the rig's rate) is searched for
    impacts: peaks at least 0.8 of a 2·BSF period apart standing above
    ``IMPACT_THRESHOLD`` times the envelope's median (a struck passage in the
    rig stands 15-30 times over it). Their count over the passages in the
    record is the share struck; ``fault.ball_track_offset`` (where on the ball
    the spall lies, relative to the track) is the offset at which the rig's run
    of the record's class, counted the same way, has that share (bisection on
    the simulated share, so partial contacts and the threshold count alike on
    both sides; the median over the ball records). A share the rig cannot get
    down to puts the spall off the track by four wanders.

Everything else in the base preset is kept, and the output says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.recordings import Recording

__all__ = ["Calibrated", "calibrate", "record_overrides", "simulate_like", "at_rate",
           "write_preset", "CalibrationError"]

#: fault.start_angle (rad) of CWRU's outer-race positions.
OUTER_ANGLES = {"centred": 3 * math.pi / 2, "orthogonal": 0.0, "opposite": math.pi / 2,
                "": 3 * math.pi / 2}
SETTLE, SECONDS = 0.3, 2.0   # s of each simulated run discarded, and kept, per record
IMPACT_THRESHOLD = 6.0   # F4: an impact stands this many times over the envelope's median


class CalibrationError(ValueError):
    """Records that cannot calibrate anything (the message says what is missing)."""


@dataclass(frozen=True)
class Calibrated:
    """One value set by the calibration: the key, the value and where it came from."""

    key: str
    value: float
    source: str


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


# --- the healthy records: the background -------------------------------------------------

def _lines(records, bg):
    """B1: {key: (value, note)} of the shaft and motor lines."""
    per = {k: [] for k in ("unbalance_level", "misalignment_level", "looseness_level",
                           "electrical_level", "slot_level")}
    f_line = bg.line_frequency
    for r in records:
        x, fs, fr = r.signal, r.sample_rate, r.speed / (2 * math.pi)
        scale = (bg.reference_speed / r.speed) ** 2

        def clear(freq):
            return f_line <= 0 or abs(freq / f_line - round(freq / f_line)) * f_line > 2.0
        for key, k in (("unbalance_level", 1), ("misalignment_level", 2)):
            per[key].append(_line_amplitude(x, fs, k * fr) * scale)
        loose = [k * _line_amplitude(x, fs, k * fr) * scale
                 for k in range(3, max(3, bg.looseness_harmonics) + 1) if clear(k * fr)]
        if loose:
            per["looseness_level"].append(float(np.median(loose)))
        if f_line > 0:
            per["electrical_level"].append(_line_amplitude(x, fs, 2 * f_line))
        if bg.slot_count > 0:
            per["slot_level"].append(_line_amplitude(x, fs, bg.slot_count * fr))
    return {k: float(np.median(v)) for k, v in per.items() if v}


def _line_mask(f, records, bg, width=3.0):
    keep = np.ones(f.size, bool)
    for r in records:
        fr = r.speed / (2 * math.pi)
        for k in range(1, 40):
            keep &= np.abs(f - k * fr) > width
    if bg.line_frequency > 0:
        for k in range(1, 40):
            keep &= np.abs(f - k * bg.line_frequency) > width
    return keep


def _sensor_floor(records, sim_rate):
    """B2: (noise_stddev at sim_rate, floor PSD) from records sampled at 2x the rig or more."""
    floors = []
    for r in records:
        f, p = _welch(r.signal, r.sample_rate, 10.0)
        nyq = r.sample_rate / 2
        floors.append(float(np.median(p[(f >= 0.6 * nyq) & (f < 0.75 * nyq)])))
    if not floors:
        return None, 0.0
    s = float(np.median(floors))
    return math.sqrt(s * sim_rate / 2.0), s


def _running_noise(records, bg, floor_psd, rate):
    """B3: (level RMS m/s², corner Hz) fitted to 20 Hz - 1 kHz."""
    fits = []
    for r in records:
        x = at_rate(r.signal, r.sample_rate, min(rate, r.sample_rate))
        f, p = _welch(x, min(rate, r.sample_rate), 1.0)
        m = (f >= 20) & (f <= 1000) & _line_mask(f, [r], bg)
        y = np.log(np.maximum(p[m] - floor_psd, 1e-3 * p[m]))
        best = None
        for fc in np.geomspace(30.0, 1000.0, 200):
            shape = -np.log1p((f[m] / fc) ** 2)
            log_s0 = float(np.mean(y - shape))
            err = float(np.mean((y - shape - log_s0) ** 2))
            if best is None or err < best[0]:
                best = (err, fc)
        fc = best[1]
        power = float(np.maximum(p[m] - floor_psd, 0.0).sum() * (f[1] - f[0]))
        lo, hi = float(f[m][0]), float(f[m][-1])
        # level^2 = power of the whole spectrum; the band holds this share of it:
        share = (math.atan(hi / fc) - math.atan(lo / fc)) / (math.pi / 2)
        share *= float(m.sum()) / float(((f >= lo) & (f <= hi)).sum())   # lines left out
        fits.append((math.sqrt(power / share), fc))
    return float(np.median([a for a, _ in fits])), float(np.median([c for _, c in fits]))


def _mode_band(path):
    lo = min(getattr(path, f"mode{k}_frequency") * (1 - 3 * getattr(path, f"mode{k}_damping"))
             for k in (1, 2, 3))
    hi = max(getattr(path, f"mode{k}_frequency") * (1 + 3 * getattr(path, f"mode{k}_damping"))
             for k in (1, 2, 3))
    return lo, hi


def _random_force(config, records, floor_psd, seconds):
    """B4: the random force (N) whose response fills the healthy records' mode band."""
    path, bg = config.path, config.background
    lo, hi = _mode_band(path)
    rate = config.sampling.rate
    quiet = {"background.unbalance_level": 0.0, "background.misalignment_level": 0.0,
             "background.looseness_level": 0.0, "background.looseness_subharmonic": 0.0,
             "background.electrical_level": 0.0, "background.slot_level": 0.0,
             "background.slot_sideband_level": 0.0, "background.running_noise_level": 0.0,
             "background.impact_rate": 0.0, "background.random_force_stddev": 1.0,
             "sensor.noise_stddev": 0.0}
    out = []
    for r in records:
        common = min(rate, r.sample_rate)
        x = at_rate(r.signal, r.sample_rate, common)
        f, p = _welch(x, common, 10.0)
        real = _band_power(f, p, lo, hi)
        real -= floor_psd * (hi - lo)
        fc, level = bg.running_noise_corner, bg.running_noise_level
        s0 = level ** 2 / (math.pi * fc / 2.0)
        real -= s0 * fc * (math.atan(hi / fc) - math.atan(lo / fc))
        y = at_rate(simulate_like(config, r, seconds, extra=quiet), rate, common)
        fs_, ps_ = _welch(y, common, 10.0)
        unit = _band_power(fs_, ps_, lo, hi)
        out.append(math.sqrt(max(real, 0.0) / unit) if unit > 0 else 0.0)
    return float(np.median(out))


# --- the fault records: the housing and the impacts ---------------------------------------

def _modes(records, rate):
    """F1: [(frequency Hz, damping)] of the three strongest peaks, by frequency."""
    from scipy import signal

    top = 0.4 * rate
    spectra, f = [], None
    for r in records:
        common = min(rate, r.sample_rate)
        x = at_rate(r.signal, r.sample_rate, common)
        f_, p = _welch(x, common, 20.0)
        m = (f_ >= 800.0) & (f_ <= min(top, 0.4 * common))
        if f is None:
            f = f_[m]
        spectra.append(np.interp(f, f_, p) / p[m].sum())
    med = np.median(spectra, axis=0)
    smooth = np.convolve(med, np.ones(5) / 5, mode="same")
    peaks, _ = signal.find_peaks(smooth, distance=max(1, int(300.0 / (f[1] - f[0]))))
    if peaks.size == 0:
        raise CalibrationError("the fault records show no spectral peak from 800 Hz up")
    best = sorted(peaks[np.argsort(smooth[peaks])[::-1][:3]])
    modes = []
    for k in best:
        k = int(k - 2 + np.argmax(med[max(0, k - 2):k + 3]))   # the raw peak near it
        half = med[k] / 2.0
        lo, hi = k, k
        while lo > 0 and med[lo] > half:
            lo -= 1
        while hi < med.size - 1 and med[hi] > half:
            hi += 1
        zeta = float(np.clip((f[hi] - f[lo]) / (2.0 * f[k]), 0.005, 0.2))
        modes.append((float(f[k]), zeta))
    while len(modes) < 3:
        modes.append(modes[-1])
    return modes, f, spectra


def _record_peaks(f, spectra, modes):
    """The peak nearest each mode in each record's spectrum (F3): (records, 3) Hz."""
    out = []
    for s in spectra:
        row = []
        for fm, z in modes:
            m = np.abs(f - fm) <= max(2 * z * fm, 60.0)
            row.append(float(f[m][np.argmax(s[m])]) if m.any() else fm)
        out.append(row)
    return np.array(out)


def _gain_ratios(config, records, seconds):
    """F2: (records, 3) real over rig RMS in each mode's half-power band."""
    path, rate = config.path, config.sampling.rate
    out = []
    for r in records:
        common = min(rate, r.sample_rate)
        x = at_rate(r.signal, r.sample_rate, common)
        y = at_rate(simulate_like(config, r, seconds), rate, common)
        fx, px = _welch(x, common, 10.0)
        fy, py = _welch(y, common, 10.0)
        row = []
        for k in (1, 2, 3):
            fm = getattr(path, f"mode{k}_frequency")
            z = getattr(path, f"mode{k}_damping")
            lo, hi = fm * (1 - z), fm * (1 + z)
            row.append(math.sqrt(_band_power(fx, px, lo, hi) / max(_band_power(fy, py, lo, hi),
                                                                    1e-300)))
        out.append(row)
    return np.array(out)


def _struck_share(record, rate) -> float:
    """F4: the share of a ball record's 2·BSF passages with an impact over the threshold."""
    from scipy import signal

    from ..physics.kinematics import frequency_ratios

    b = record.bearing
    ratios = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count, b.contact_angle)
    rate_2bsf = 2.0 * ratios.bsf * record.speed / (2 * math.pi)
    common = min(rate, record.sample_rate)
    x = at_rate(record.signal, record.sample_rate, common)
    sos = signal.butter(4, [1000.0, 0.4 * common], "bandpass", fs=common, output="sos")
    env = np.abs(signal.hilbert(signal.sosfiltfilt(sos, x - x.mean())))
    peaks, _ = signal.find_peaks(env, height=IMPACT_THRESHOLD * np.median(env),
                                 distance=max(1, int(0.8 * common / rate_2bsf)))
    return peaks.size / (x.size / common * rate_2bsf)


def _track_offset(config, record, share, rate, seconds) -> float:
    """F4: the offset (rad) at which the rig's run of the record's class has the record's
    struck share, counted the same way (bisection on the simulated share)."""
    from ..physics.intermittency import track_half_angle

    fault = config.fault
    half = track_half_angle(fault.ball_track_width, record.diameter, record.bearing.ball_diameter)
    lo, hi = 0.0, min(half + 4.0 * fault.ball_axis_wander, math.pi / 2)

    def rig_share(offset):
        x = simulate_like(config, record, seconds, extra={"fault.ball_track_offset": offset})
        return _struck_share(Recording(record.path, x, float(rate), record.speed,
                                       record.bearing, "ball", record.diameter), rate)
    if rig_share(lo) <= share:
        return lo
    if rig_share(hi) >= share:
        return hi
    for _ in range(7):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rig_share(mid) > share else (lo, mid)
    return 0.5 * (lo + hi)


def calibrate(records, config, *, seconds: float = SECONDS, rounds: int = 3, log=None):
    """The base ``config`` calibrated against ``records``: (new Config, [Calibrated]).

    Args:
        records: :class:`~bearing_sim_ros.io.recordings.Recording` objects; the healthy
            ones (fault ``none``) calibrate the background, the fault ones the housing.
        config: the realistic preset to start from (``path.enabled`` must be on).
        seconds: simulated seconds per record in F2 and B4.
        log: a callable for progress lines (None: quiet).
    """
    say = log or (lambda line: None)
    if not config.path.enabled:
        raise CalibrationError("the base preset has path.enabled: false; calibrate a realistic "
                               "preset (config/cwru_realistic_12k.yaml)")
    healthy = [r for r in records if r.fault == "none"]
    faults = [r for r in records if r.fault in ("inner", "outer", "ball")]
    if not healthy and not faults:
        raise CalibrationError("no labelled records: calibration needs healthy records "
                               "(background) or fault records (housing), or both")
    rate = config.sampling.rate
    sim_rate = rate * config.sampling.oversample
    values: list[Calibrated] = []
    changes: dict = {}

    def put(key, value, source):
        changes[key] = value
        values.append(Calibrated(key, value, source))

    def names(rs):
        s = [r.path.rsplit("/", 1)[-1] for r in rs]
        return ", ".join(s) if len(s) <= 3 else f"{len(s)} records ({s[0]}, ...)"

    floor_psd = 0.0
    if healthy:
        hn = names(healthy)
        say(f"background from {hn}")
        bg = config.background
        for key, value in _lines(healthy, bg).items():
            put(f"background.{key}", round(value, 6), f"B1 line amplitude, {hn}")
        fine = [r for r in healthy if r.sample_rate >= 2 * rate]
        sigma, floor_psd = _sensor_floor(fine, sim_rate)
        if sigma is not None:
            put("sensor.noise_stddev", round(sigma, 5), f"B2 white floor, {names(fine)}")
        config = config.with_overrides(changes)
        level, corner = _running_noise(healthy, config.background, floor_psd, rate)
        put("background.running_noise_level", round(level, 5), f"B3 PSD fit, {hn}")
        put("background.running_noise_corner", round(corner, 1), f"B3 PSD fit, {hn}")
        config = config.with_overrides(changes)

    if faults:
        fn = names(faults)
        say(f"housing modes from {fn}")
        modes, f, spectra = _modes(faults, rate)
        for k, (fm, z) in enumerate(modes, 1):
            put(f"path.mode{k}_frequency", round(fm, 1), f"F1 median PSD peak, {fn}")
            put(f"path.mode{k}_damping", round(z, 4), f"F1 half-power bandwidth, {fn}")
        config = config.with_overrides(changes)
        ratios = None
        for i in range(rounds):
            if healthy:
                force = _random_force(config, healthy, floor_psd, seconds)
                changes["background.random_force_stddev"] = round(force, 5)
                config = config.with_overrides(changes)
            ratios = _gain_ratios(config, faults, seconds)
            scale = np.median(ratios, axis=0)
            say(f"round {i + 1}: mode gains x {', '.join(f'{s:.3f}' for s in scale)}")
            for k in (1, 2, 3):
                changes[f"path.mode{k}_gain"] = round(
                    float(getattr(config.path, f"mode{k}_gain") * scale[k - 1]), 5)
            config = config.with_overrides(changes)
        for k in (1, 2, 3):
            put(f"path.mode{k}_gain", changes[f"path.mode{k}_gain"],
                f"F2 band RMS real/rig, median of {len(faults)} records, {rounds} rounds")
        if healthy:
            force = _random_force(config, healthy, floor_psd, seconds)
            put("background.random_force_stddev", round(force, 5),
                f"B4 mode-band power, {names(healthy)}")
        # F3: the spread over the installations (one per class at CWRU).
        classes = sorted({r.label for r in faults})
        if len(classes) >= 2:
            peaks = _record_peaks(f, spectra, modes)
            rel = peaks / np.array([m for m, _ in modes])[None, :]
            per_class = [np.median(rel[[r.label == c for r in faults]], axis=0) for c in classes]
            half = math.sqrt(3.0) * float(np.std(np.log(per_class)))
            put("installation.mode_frequency_spread", round(min(max(half, 0.0), 0.5), 4),
                f"F3 spread of the mode peaks over {len(classes)} installations")
            logr = np.log(np.maximum(ratios, 1e-12))
            per_class = []
            for kind in sorted({r.fault for r in faults}):
                rows = [np.median(logr[[r.label == c for r in faults]], axis=0)
                        for c in classes if c.startswith(kind + " ")]
                if len(rows) >= 2:     # relative to its type: the type's physics is not spread
                    per_class += list(np.array(rows) - np.median(rows, axis=0))
            per_class = np.array(per_class) if per_class else np.zeros((1, 3))
            put("installation.mode_gain_spread",
                round(float(min(max(math.exp(math.sqrt(3.0) * np.std(per_class)), 1.0), 10.0)), 4),
                f"F3 spread of the band gains over {len(classes)} installations")
        config = config.with_overrides(changes)
    balls = [r for r in faults if r.fault == "ball"]
    if balls and config.fault.ball_axis_wander > 0:
        shares = [_struck_share(r, rate) for r in balls]
        offsets = [_track_offset(config, r, s, rate, seconds) for s, r in zip(shares, balls)]
        say(f"ball records: struck shares {', '.join(f'{s:.3f}' for s in shares)}")
        put("fault.ball_track_offset", round(float(np.median(offsets)), 4),
            f"F4 struck share {float(np.median(shares)):.3f}, {names(balls)}")
        config = config.with_overrides(changes)
    return config, values


from .preset_writer import write_preset  # noqa: E402  (re-exported: the command's writer)
