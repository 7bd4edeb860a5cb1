"""The reference detector's parts, each against an independent computation or its
documented rule (docs/diagnosis.md): the spectral kurtosis and band level, the
kurtogram's band search, the angle and time bookkeeping of the window, the
band-by-band judging, the confidence formula and the order spectrum's grid."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.diagnosis import detector as diagnosis
from bearing_sim_ros.diagnosis.detector import (LEVELS, MAX_CHECKS, Band, EnvelopeDetector, kurtogram,
                                       kurtogram_bands, spectral_kurtosis)
from bearing_sim_ros.physics.kinematics import frequency_ratios

FS = 48000.0
RATIOS = frequency_ratios(0.052, 0.0119, 8, 0.0)


def frames_power(x, n):
    """|X|^2 of each half-overlapping Hann frame of n samples, by hand (frames x bins)."""
    win = signal.get_window("hann", n)
    starts = range(0, x.size - n + 1, n // 2)
    return np.array([np.abs(np.fft.rfft(win * x[s:s + n])) ** 2 for s in starts]), win


@pytest.mark.parametrize("n", [8, 64, 512])
def test_spectral_kurtosis_and_band_rms_equal_a_hand_framed_stft(n):
    rng = np.random.default_rng(n)
    x = rng.normal(0.0, 1.0, 24000)
    x[::997] += 30.0                                      # a few impacts
    f, sk, rms = spectral_kurtosis(x, FS, n)
    p, win = frames_power(x, n)
    mean = p.mean(axis=0)
    np.testing.assert_allclose(f, np.arange(n // 2 + 1) * FS / n)
    np.testing.assert_allclose(sk, (p * p).mean(axis=0) / mean ** 2 - 2.0, rtol=1e-9)
    # Parseval: a frame's variance is sum |X_k|^2 (x2 one-sided) / (n sum w^2); the band
    # f +- fs/n holds bin k and half of each neighbour.
    band = np.convolve(mean, [0.5, 1.0, 0.5], mode="same")
    np.testing.assert_allclose(rms, np.sqrt(2.0 * band / (n * (win * win).sum())), rtol=1e-9)


def test_white_noise_has_zero_sk_and_the_band_rms_of_its_share_of_the_spectrum():
    x = np.random.default_rng(1).normal(0.0, 2.0, 480000)
    n = 64
    _, sk, rms = spectral_kurtosis(x, FS, n)
    inner = slice(2, n // 2 - 1)
    assert np.all(np.abs(sk[inner]) < 0.1)
    # A band 2 fs/n wide of white noise of sigma 2 holds (2 fs/n)/(fs/2) of its variance.
    np.testing.assert_allclose(rms[inner], 2.0 * math.sqrt(4.0 / n), rtol=0.05)


def test_a_steady_tone_has_sk_minus_one_and_a_silent_bin_sk_zero():
    n = 64
    t = np.arange(48000) / FS
    x = np.sin(2 * math.pi * 6000.0 * t)                  # on bin 8 of 64
    _, sk, _ = spectral_kurtosis(x, FS, n)
    assert sk[8] == pytest.approx(-1.0, abs=1e-9)
    _, sk0, rms0 = spectral_kurtosis(np.zeros(4096), FS, n)
    assert np.all(sk0 == 0.0) and np.all(rms0 == 0.0)


def candidates(x, fs, *, min_bandwidth=0.0, fmin=500.0, fmax=None, levels=LEVELS):
    """Every band f +- fs/N inside [fmin, fmax] and wide enough, most impulsive first."""
    fmax = 0.45 * fs if fmax is None else fmax
    cands = []
    for n in levels:
        half = fs / n
        if n > x.size // 4 or 2 * half < min_bandwidth:
            continue
        f, sk, _ = spectral_kurtosis(x, fs, n)
        cands += [(float(sk[i]), float(f[i] - half), float(f[i] + half), n)
                  for i in range(f.size) if f[i] - half >= fmin and f[i] + half <= fmax]
    cands.sort(key=lambda c: -c[0])
    return [Band(lo, hi, k, n) for k, lo, hi, n in cands]


def reference_bands(x, fs, *, count=1, **kw):
    """The kurtogram's rule written out plainly (no level floor): the most impulsive
    candidates, each distinct from those taken."""
    out = []
    for c in candidates(x, fs, **kw):
        k, lo, hi, n = c.kurtosis, c.lo, c.hi, c.nperseg
        if len(out) == count:
            break
        if all(hi <= b.lo or b.hi <= lo for b in out):
            out.append(Band(lo, hi, k, n))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kurtogram_bands_are_the_most_impulsive_distinct_bands(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 1.0, 12000)
    ring = np.exp(-np.arange(200) / 30.0) * np.sin(2 * math.pi * 9000.0 * np.arange(200) / FS)
    for at in rng.integers(0, 11000, 12):
        x[at:at + 200] += 8.0 * ring
    got = kurtogram_bands(x, FS, min_bandwidth=1500.0, count=4)
    want = reference_bands(x, FS, min_bandwidth=1500.0, count=4)
    assert got == want and len(got) == 4
    for i, a in enumerate(got):
        for b in got[:i]:
            assert a.hi <= b.lo or b.hi <= a.lo                  # distinct
    assert kurtogram(x, FS, min_bandwidth=1500.0) == want[0]


def test_a_band_may_touch_fmin_and_fmax_but_not_cross_them():
    x = np.random.default_rng(3).normal(size=4096)
    # With N = 8 the bands are 2 x 6 kHz wide around multiples of 6 kHz: the one around
    # 12 kHz spans exactly 6..18 kHz.
    got = kurtogram_bands(x, FS, fmin=6000.0, fmax=18000.0, levels=(8,), count=5)
    assert [(b.lo, b.hi) for b in got] == [(6000.0, 18000.0)]
    assert kurtogram_bands(x, FS, fmin=6000.0 + 1e-9, fmax=18000.0, levels=(8,)) == []
    assert kurtogram_bands(x, FS, fmin=6000.0, fmax=18000.0 - 1e-9, levels=(8,)) == []


def test_no_band_falls_back_to_the_whole_range():
    x = np.random.default_rng(4).normal(size=4096)
    assert kurtogram(x, FS, min_rms=1e9) == Band(500.0, 0.45 * FS, 0.0, 0)
    assert kurtogram(x, FS, fmin=800.0, fmax=9000.0, min_rms=1e9) == Band(800.0, 9000.0, 0.0,
                                                                          0)


def test_quiet_impulsive_bands_are_screened_out_before_the_filter_checks():
    # Loud Gaussian noise below 4 kHz (SK about 0) and faint impacts ringing at 15 kHz
    # (SK large, a band level of about 1e-4): more than MAX_CHECKS faint bands outrank the
    # loud ones. The Parseval screen keeps them out; without it, the filter checks would
    # be spent on them and no band found.
    rng = np.random.default_rng(5)
    x = signal.sosfilt(signal.butter(8, 4000.0, fs=FS, output="sos"), rng.normal(0, 1, 24000))
    spikes = np.zeros(x.size)
    spikes[300::1500] = 1e-3
    x += signal.sosfilt(signal.butter(4, 10000.0, "highpass", fs=FS, output="sos"), spikes)
    ranked = candidates(x, FS, min_bandwidth=1000.0)
    assert all(c.lo > 8000.0 for c in ranked[:MAX_CHECKS + 1])      # faint ones first
    got = kurtogram_bands(x, FS, min_bandwidth=1000.0, min_rms=0.05)
    assert len(got) == 1 and got[0].hi <= 8000.0
    # The filter decides after the screen: a band screened in but below min_rms is dropped.
    level = np.std(signal.sosfilt(diagnosis._sos(got[0].lo, got[0].hi, FS), x))
    assert kurtogram_bands(x, FS, min_bandwidth=1000.0, min_rms=level) == got
    assert kurtogram_bands(x, FS, min_bandwidth=1000.0, min_rms=level * (1 + 1e-9)) != got


def steady(det, speed, seconds=1.0, block=480, sizes=None, level=0.0, seed=0):
    """Push ``seconds`` of noise of ``level`` at a constant shaft ``speed`` (rad/s)."""
    rng = np.random.default_rng(seed)
    sizes = sizes or [block] * int(round(seconds * FS / block))
    t = 0.0
    for n in sizes:
        det.push(t, rng.normal(0.0, level, n) if level else np.zeros(n), speed * t, speed)
        t += n / FS


def test_below_min_speed_a_window_is_not_judged():
    for speed, judged in ((19.95, False), (20.05, True)):
        det = EnvelopeDetector(RATIOS, FS)
        steady(det, speed, level=0.5)
        v = det.evaluate()
        assert v.speed == pytest.approx(speed, rel=1e-12)      # first to last sample
        assert (v.notes == ("shaft too slow to judge",)) is not judged
        if not judged:
            assert v.kind == "none" and v.confidence == 0.0 and v.scores == {}
            assert v.band == (0.0, 0.0) and v.spectral_kurtosis == 0.0 and math.isnan(
                v.kurtosis)


def test_no_band_above_the_floor_is_healthy_with_confidence_one():
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0, level=1e-4)
    v = det.evaluate()
    assert (v.kind, v.confidence) == ("none", 1.0)
    assert v.notes == ("no band above 0.02 m/s^2: nothing a sensor could resolve",)
    assert v.band == (0.0, 0.0) and v.spectral_kurtosis == 0.0 and v.snr == {}


def test_angles_and_window_times_follow_blocks_of_any_size():
    # Blocks of uneven sizes, the next to last the smallest, each at its own steady speed:
    # every sample's angle is exact, to the last sample of the last block.
    need = 2000
    det = EnvelopeDetector(RATIOS, FS, window=need / FS)
    sizes = [700, 900, 300, 1100]
    speeds = [90.0, 100.0, 110.0, 120.0]
    t0 = np.cumsum([0] + sizes[:-1]) / FS
    a0 = np.cumsum([0.0] + [w * n / FS for w, n in zip(speeds[:-1], sizes[:-1])])
    rng = np.random.default_rng(7)
    for t, a, w, n in zip(t0, a0, speeds, sizes):
        det.push(t, rng.normal(0.0, 0.5, n), a, w)
    assert det._samples == sum(sizes[1:]) and det._samples - 900 < need    # first dropped
    t = (700 + np.arange(det._samples)) / FS
    k = np.searchsorted(t0, t, side="right") - 1
    want = a0[k] + np.take(speeds, k) * (t - t0[k])
    np.testing.assert_allclose(det._angles(), want, rtol=0, atol=1e-12)
    v = det.evaluate()                 # judged: x and theta are the last `need` samples
    assert v.notes[0].startswith("band ")
    assert v.speed == pytest.approx((want[-1] - want[-need]) / ((need - 1) / FS), rel=1e-12)
    assert v.t_end == pytest.approx(sum(sizes) / FS, abs=1e-12)
    assert v.t_start == pytest.approx((sum(sizes) - need) / FS, abs=1e-12)


class _Judge:
    """Stands in for the kurtogram and the line analysis: fixed bands, fixed evidence."""

    def __init__(self, monkeypatch, bands, evidence):
        self.bands, self.evidence, self.calls = bands, evidence, []
        monkeypatch.setattr(diagnosis, "kurtogram_bands", lambda *a, **k: list(bands))
        monkeypatch.setattr(EnvelopeDetector, "_judge",
                            lambda det, x, theta, band, f_r, families: self.judge(det, band))

    def judge(self, det, band):
        i = self.bands.index(band)
        self.calls.append(i)
        over = dict(self.evidence[i])
        scores = {k: v + (det.outer_threshold if k == "outer" else det.line_threshold)
                  for k, v in over.items()}
        return band, over, scores, {}, 3.0


def detector_with(monkeypatch, bands, evidence):
    judge = _Judge(monkeypatch, bands, evidence)
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0)
    return det, judge


def b(k, i=0):
    return Band(1000.0 + 2000.0 * i, 2000.0 + 2000.0 * i, k, 64)


NO_CASE = {"outer": -5.0, "inner": -3.0, "ball": -8.0}


def test_an_impulsive_band_without_a_case_hands_over_to_the_next(monkeypatch):
    case = {"outer": -5.0, "inner": 4.0, "ball": -8.0}
    stronger = {"outer": -5.0, "inner": 9.0, "ball": -8.0}
    # Impulsive, no case: the second is judged; it makes one, and the third is not judged.
    det, judge = detector_with(monkeypatch, [b(6.0, 0), b(5.0, 1), b(4.0, 2)],
                               [NO_CASE, case, stronger])
    v = det.evaluate()
    assert judge.calls == [0, 1] and v.kind == "inner" and v.band == (3000.0, 4000.0)
    # Not impulsive (SK below outer_min_sk), no case: nothing more is judged.
    det, judge = detector_with(monkeypatch, [b(1.9, 0), b(5.0, 1)], [NO_CASE, case])
    assert det.evaluate().kind == "none" and judge.calls == [0]
    # SK exactly outer_min_sk counts as impulsive.
    det, judge = detector_with(monkeypatch, [b(2.0, 0), b(5.0, 1)], [NO_CASE, case])
    assert det.evaluate().kind == "inner" and judge.calls == [0, 1]
    # Every band impulsive and none makes a case: all are judged, the least bad decides.
    better = {"outer": -5.0, "inner": -1.0, "ball": -8.0}
    det, judge = detector_with(monkeypatch, [b(6.0, 0), b(5.0, 1), b(4.0, 2)],
                               [NO_CASE, better, NO_CASE])
    v = det.evaluate()
    assert judge.calls == [0, 1, 2] and v.kind == "none" and v.band == (3000.0, 4000.0)


@pytest.mark.parametrize("sk, evidence", [
    (1.5, {"outer": -5.0, "inner": 4.0, "ball": 1.0}),      # margin 0.3, impulsive 0.5
    (2.4, {"outer": -5.0, "inner": 0.5, "ball": 0.2}),      # barely a case
    (8.0, {"outer": -5.0, "inner": -7.0, "ball": 25.0}),    # margin and SK saturated
    (math.nan, {"outer": 2.0, "inner": 1.0, "ball": -1.0}),  # a fixed band: SK unknown
    (2.5, {"outer": -5.0, "inner": -2.0, "ball": -4.0}),    # healthy
])
def test_confidence_is_the_documented_formula(monkeypatch, sk, evidence):
    det, _ = detector_with(monkeypatch, [b(sk)], [evidence])
    v = det.evaluate()
    ranked = sorted(evidence.values(), reverse=True)
    best, second = ranked[0], ranked[1]
    c = 1.0 / (1.0 + math.exp(-best / 3.0))
    if best < 0.0:
        assert v.kind == "none" and v.confidence == pytest.approx(1.0 - c, rel=1e-12)
        return
    m = min(max((best - second) / 10.0, 0.0), 1.0)
    i = 1.0 if math.isnan(sk) else min(sk / 3.0, 1.0)
    assert v.kind == max(evidence, key=evidence.get)
    assert v.confidence == pytest.approx(c * (0.5 + 0.5 * m) * (0.5 + 0.5 * i), rel=1e-12)


def test_the_order_spectrum_measures_a_line_midway_between_bins_at_full_height():
    # 2 s at 25 Hz, 50 revolutions: a raw bin is 1/50 order. A line half a bin off the raw
    # grid lies on the spectrum's grid, four times finer, and reads its amplitude.
    n, revs, f_r = 96000, 50.0, 25.0
    dtheta = 2 * math.pi * revs / n
    theta = np.arange(n) * dtheta
    order = 7.0 + 0.5 / revs
    spec = diagnosis._spectrum(0.3 * np.cos(order * theta), f_r, n, dtheta)
    np.testing.assert_allclose(np.diff(spec.freqs[:3]), f_r / (4 * revs))
    k = np.argmax(spec.amplitude)
    assert spec.freqs[k] == pytest.approx(order * f_r, rel=1e-12)
    assert spec.amplitude[k] == pytest.approx(0.3, rel=2e-3)


@pytest.fixture
def checks(monkeypatch):
    """The lower edge of every band the kurtogram measures with a real filter."""
    seen = []
    real = diagnosis._sos
    monkeypatch.setattr(diagnosis, "_sos", lambda lo, hi, fs: seen.append(lo) or real(lo, hi, fs))
    return seen


def test_the_filter_checks_stop_after_max_checks_per_band_asked_for(checks):
    # White noise: every band of N = 16 or 32 has a Parseval level above half of
    # min_rms = 0.6 (0.5 and 0.35) and a filtered level below it, so each candidate
    # costs a filter check and fails. 17 candidates, and the checks stop at 8 per band.
    x = np.random.default_rng(6).normal(0.0, 1.0, 24000)
    assert len(candidates(x, FS, levels=(16, 32))) == 17
    for count in (1, 2):
        checks.clear()
        assert kurtogram_bands(x, FS, levels=(16, 32), min_rms=0.6, count=count) == []
        assert len(checks) == MAX_CHECKS * count
    checks.clear()
    assert kurtogram_bands(x, FS, levels=(16, 32), min_rms=0.0, count=3) != []
    assert checks == []                                 # no floor, no filter


def test_the_reported_kurtosis_is_pearson_s_three_for_gaussian_noise():
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0, level=0.5)
    v = det.evaluate()
    assert v.notes[0].startswith("band ") and v.kind == "none"
    assert v.kurtosis == pytest.approx(3.0, abs=0.15)
    assert abs(v.spectral_kurtosis) < 0.5


def test_the_detector_s_options_are_keywords():
    with pytest.raises(TypeError):
        EnvelopeDetector(RATIOS, FS, 2.0)
    det = EnvelopeDetector(ratios=RATIOS, sample_rate=FS, window=2.0)
    assert det.window == 2.0 and det.fs == FS


@pytest.mark.parametrize("evidence", [0.0, 0.5])
def test_a_case_exactly_at_the_threshold_stops_the_search(monkeypatch, evidence):
    case = {"outer": -5.0, "inner": evidence, "ball": -8.0}
    stronger = {"outer": -5.0, "inner": 9.0, "ball": -8.0}
    det, judge = detector_with(monkeypatch, [b(6.0, 0), b(5.0, 1), b(4.0, 2)],
                               [NO_CASE, case, stronger])
    v = det.evaluate()
    assert judge.calls == [0, 1] and v.kind == "inner"


def test_the_filter_is_a_fourth_order_butterworth_band_pass():
    sos = diagnosis._sos(2000.0, 6000.0, FS)
    assert sos.shape == (4, 6)                           # 8 poles: 4th order, band-pass
    w, h = signal.sosfreqz(sos, worN=[2000.0, 6000.0, 3464.1, 1000.0], fs=FS)
    np.testing.assert_allclose(np.abs(h[:2]), 1 / math.sqrt(2), rtol=1e-6)   # -3 dB edges
    assert abs(h[2]) == pytest.approx(1.0, abs=1e-6)
    # An octave below the lower edge: about -35 dB.
    assert -37.0 < 20 * math.log10(abs(h[3])) < -32.0      # order 3: -26 dB, order 5: -43


def test_min_speed_decides_exactly_at_its_value():
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 30.0, level=0.5)
    s = det.evaluate().speed
    for limit, judged in ((s, True), (math.nextafter(s, math.inf), False)):
        det = EnvelopeDetector(RATIOS, FS, min_speed=limit)
        steady(det, 30.0, level=0.5)
        assert (det.evaluate().notes == ("shaft too slow to judge",)) is not judged


def test_a_gap_is_more_than_half_a_sample_and_restarts_the_window():
    fs = 1024.0                                    # times exact in binary
    for shift, gap in ((0.5 / fs, False), (0.5 / fs + 2.0 ** -30, True)):
        det = EnvelopeDetector(RATIOS, fs, window=0.5)
        det.push(0.0, np.zeros(256), 0.0, 100.0)
        det.push(0.25 + shift, np.zeros(256), 25.0, 100.0)
        assert det._samples == (256 if gap else 512)
        assert det.ready is not gap
    # After a restart a full window makes it ready again.
    det.push(0.75, np.zeros(512), 75.0, 100.0)
    assert det._samples == 512 and det.ready


def test_the_band_search_is_asked_for_the_documented_band(monkeypatch):
    asked = {}

    def bands(x, fs, **kw):
        asked.update(kw)
        return []
    monkeypatch.setattr(diagnosis, "kurtogram_bands", bands)
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0)
    det.evaluate()
    f_r = det.evaluate().speed / (2 * math.pi)
    r = RATIOS
    top = max(3 * r.bpfo, r.bpfi + 1.0, r.two_bsf + r.ftf)   # the first three of each family
    assert asked == {"min_bandwidth": pytest.approx(2.0 * top * f_r, rel=1e-12),
                     "min_rms": 0.02, "count": 3}
    assert 2 * r.bpfi > top                     # the fourth inner line is not part of it


def test_the_most_impulsive_band_of_the_kurtogram_alone(monkeypatch):
    # kurtogram() asks for one band: when its eight checks fail it falls back, even if a
    # ninth would have passed.
    x = np.random.default_rng(6).normal(0.0, 1.0, 24000)
    x += 3.0 * np.sin(2 * math.pi * 20000.0 * np.arange(x.size) / FS)   # SK -1: last
    assert kurtogram(x, FS, levels=(16, 32), min_rms=0.6) == Band(500.0, 0.45 * FS, 0.0, 0)
    two = kurtogram_bands(x, FS, levels=(16, 32), min_rms=0.6, count=2)
    assert two and two[0].lo < 20000.0 < two[0].hi


def test_the_default_fmin_is_500_hz_inclusive():
    x = np.random.default_rng(8).normal(size=4096)
    # fs = 4000, N = 8: the band around 1 kHz spans exactly 500..1500 Hz.
    assert [(b.lo, b.hi) for b in kurtogram_bands(x, 4000.0, levels=(8,), count=3)] == [
        (500.0, 1500.0)]
    # fs = 3996: it spans 499.5..1498.5 Hz, below the floor.
    assert kurtogram_bands(x, 3996.0, levels=(8,), count=3) == []


def test_levels_in_any_order_and_no_window_over_a_quarter_of_the_record():
    x = np.random.default_rng(9).normal(size=256)
    # 1024 is too long for 256 samples and 64 just fits; listed first, 1024 stops nothing.
    got = kurtogram_bands(x, FS, levels=(1024, 64), count=50)
    assert got and {b.nperseg for b in got} == {64}
    assert kurtogram_bands(x[:255], FS, levels=(64,), count=50) == []


def test_the_screen_lets_a_band_of_exactly_half_min_rms_through_to_the_filter(checks):
    x = np.random.default_rng(10).normal(size=4096)
    _, _, rms = spectral_kurtosis(x, FS, 8)
    f = np.arange(rms.size) * FS / 8
    inside = (f - FS / 8 >= 500.0) & (f + FS / 8 <= 0.45 * FS)
    loudest = float(rms[inside].max())
    kurtogram_bands(x, FS, levels=(8,), min_rms=2.0 * loudest)
    assert len(checks) == 1
    checks.clear()
    kurtogram_bands(x, FS, levels=(8,), min_rms=math.nextafter(2.0 * loudest, math.inf))
    assert checks == []


def test_without_impulses_the_outer_evidence_is_capped_below_its_threshold():
    # An outer race train: lines at BPFO and its harmonics far above 20 dB.
    f_r = 150.0 / (2 * math.pi)
    n = 48000
    t = np.arange(n) / FS
    x = np.random.default_rng(11).normal(0.0, 0.05, n)
    ring = np.exp(-np.arange(150) / 15.0) * np.sin(2 * math.pi * 6000.0 * np.arange(150) / FS)
    for t0 in np.arange(0.0, 0.99, 1.0 / (RATIOS.bpfo * f_r)):
        i = int(t0 * FS)
        x[i:i + 150] += ring
    det = EnvelopeDetector(RATIOS, FS)
    theta = 150.0 * t
    fams = diagnosis._families(RATIOS)
    _, over, scores, _, _ = det._judge(x, theta, Band(4000.0, 8000.0, 2.0, 64), f_r, fams)
    assert over["outer"] == scores["outer"] - 20.0 > 5.0
    _, capped, _, _, _ = det._judge(x, theta, Band(4000.0, 8000.0, 1.99, 64), f_r, fams)
    assert capped["outer"] == -1.0 and capped["inner"] == over["inner"]


def test_the_envelope_mean_is_removed_before_its_spectrum():
    # At the slowest judged speed FTF lies about 1.2 Hz from DC: a healthy window's FTF
    # line is at the noise floor only if the envelope's mean is taken out first.
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 20.5, level=0.5)
    v = det.evaluate()
    assert v.notes[0].startswith("band ") and RATIOS.ftf * 20.5 / (2 * math.pi) < 1.5
    assert abs(v.snr["ftf"]) < 12.0


def test_verdicts_say_whether_they_are_faults_and_are_order_normalised(monkeypatch):
    det, _ = detector_with(monkeypatch, [b(5.0)], [{"outer": -5.0, "inner": 3.0,
                                                     "ball": -8.0}])
    v = det.evaluate()
    assert v.faulty and v.order_normalised is True
    assert not diagnosis.Verdict("none", 1.0, 3.0, {}, {}, 100.0, 0.0, 1.0).faulty


def test_the_kurtogram_levels_are_the_documented_ones():
    text = " ".join(Path(__file__).resolve().parents[1].joinpath("docs", "diagnosis.md")
                    .read_text().split())
    lo, hi = map(int, re.search(r"window lengths (\d+) … (\d+) samples", text).groups())
    assert LEVELS == tuple(2 ** k for k in range(lo.bit_length() - 1, hi.bit_length()))
    assert (LEVELS[0], LEVELS[-1]) == (lo, hi) == (8, 1024)


def test_no_bandwidth_floor_by_default():
    x = np.random.default_rng(12).normal(size=8192)
    # At 400 Hz a window of 1024 makes bands 0.78 Hz wide: allowed unless asked otherwise.
    assert kurtogram(x, 400.0, fmin=10.0, levels=(1024,)).nperseg == 1024
    assert kurtogram_bands(x, 400.0, fmin=10.0, levels=(1024,)) != []
    assert kurtogram_bands(x, 400.0, fmin=10.0, levels=(1024,), min_bandwidth=1.0) == []


def test_the_band_search_options_are_keywords():
    x = np.zeros(4096)
    with pytest.raises(TypeError):
        kurtogram_bands(x, FS, 1000.0)
    with pytest.raises(TypeError):
        kurtogram(x, FS, 1000.0)


def test_the_order_tracked_envelope_spans_the_window_on_a_uniform_grid(monkeypatch):
    seen = {}
    real = diagnosis._spectrum

    def spectrum(env, f_r, n, dtheta):
        seen.update(env=env, n=n, dtheta=dtheta)
        return real(env, f_r, n, dtheta)
    monkeypatch.setattr(diagnosis, "_spectrum", spectrum)
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0, level=0.5)
    det.evaluate()
    theta = det._angles()
    assert seen["n"] == seen["env"].size == 48000
    assert seen["dtheta"] == (theta[-1] - theta[0]) / (48000 - 1)
    assert abs(seen["env"].mean()) < 1e-12 * np.abs(seen["env"]).max()


def test_a_window_keeps_exactly_its_length_once_full():
    det = EnvelopeDetector(RATIOS, FS)
    steady(det, 150.0, seconds=1.01)              # 101 blocks of 480
    assert det._samples == 48000 and len(det._blocks) == 100


def test_bands_and_verdicts_are_frozen_values():
    band = Band(1.0, 2.0, 3.0, 8)
    v = diagnosis.Verdict("none", 1.0, 3.0, {}, {}, 100.0, 0.0, 1.0)
    for obj, name in ((band, "lo"), (v, "kind")):
        with pytest.raises(AttributeError):
            setattr(obj, name, None)
    assert {band: 1}[Band(1.0, 2.0, 3.0, 8)] == 1


def _inner_train():
    f_r = 150.0 / (2 * math.pi)
    n = 48000
    x = np.random.default_rng(11).normal(0.0, 0.05, n)
    ring = np.exp(-np.arange(150) / 15.0) * np.sin(2 * math.pi * 6000.0 * np.arange(150) / FS)
    for t0 in np.arange(0.0, 0.99, 1.0 / (RATIOS.bpfi * f_r)):
        i = int(t0 * FS)
        x[i:i + 150] += ring * (1.0 + 0.5 * math.cos(2 * math.pi * f_r * t0))
    return x, 150.0 * np.arange(n) / FS, f_r


def test_a_huge_offset_changes_the_evidence_by_its_rounding_only():
    # The mean comes off before the band-pass: an offset of 1e9 keeps about 1e-7 of
    # resolution in the input, and the line SNRs and kurtosis move by no more.
    x, theta, f_r = _inner_train()
    det = EnvelopeDetector(RATIOS, FS)
    fams = diagnosis._families(RATIOS)
    band = Band(4000.0, 8000.0, 5.0, 64)
    _, _, _, snr0, k0 = det._judge(x, theta, band, f_r, fams)
    _, _, _, snr1, k1 = det._judge(x + 1e9, theta, band, f_r, fams)
    assert max(abs(snr1[k] - snr0[k]) for k in snr0) < 5e-5 and abs(k1 - k0) < 1e-6


def test_lines_are_read_within_one_hertz(monkeypatch):
    tols = set()
    real = diagnosis.analysis.line_snr
    monkeypatch.setattr(diagnosis.analysis, "line_snr",
                        lambda spec, f0, tol=2.0, **k: tols.add(tol) or real(spec, f0, tol, **k))
    x, theta, f_r = _inner_train()
    det = EnvelopeDetector(RATIOS, FS)
    det._judge(x, theta, Band(4000.0, 8000.0, 5.0, 64), f_r, diagnosis._families(RATIOS))
    text = " ".join((Path(__file__).resolve().parents[1] / "docs" / "diagnosis.md")
                    .read_text().split())
    tol = float(re.search(r"the largest within ±(\d+(?:\.\d+)?) Hz of where theory", text)[1])
    assert tols == {tol} == {1.0}


def test_a_silent_signal_gives_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, sk, rms = spectral_kurtosis(np.zeros(4096), FS, 64)
    assert np.all(sk == 0.0) and np.all(rms == 0.0)
