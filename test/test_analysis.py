"""analysis.py's recipe (docs/model.md) on signals whose answers are known exactly: an
amplitude-modulated carrier, hand-built spectra, an impact train of a period between
samples, and impacts whose amplitudes are modulated."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.dsp.analysis import (DEFAULT_BAND, Spectrum, autocorrelation_period, envelope,
                                      envelope_spectrum, impact_modulation, line_amplitude,
                                      line_frequency, line_snr)

FS = 20000.0


def am(fs=FS, seconds=1.0, fm=100.0, depth=0.5, carrier=3000.0, offset=0.0):
    t = np.arange(int(fs * seconds)) / fs
    return t, offset + (1.0 + depth * np.cos(2 * math.pi * fm * t)) * np.sin(
        2 * math.pi * carrier * t)


def test_the_envelope_of_an_am_carrier_is_its_modulation_mean_kept():
    t, x = am(offset=3.0)                    # a DC offset is not part of the envelope
    env = envelope(x, FS)
    mid = slice(2000, -2000)
    np.testing.assert_allclose(env[mid], (1.0 + 0.5 * np.cos(2 * math.pi * 100.0 * t))[mid],
                               atol=2e-3)
    assert env.mean() == pytest.approx(1.0, abs=5e-3)


def test_the_band_is_applied_and_kept_below_nyquist():
    t = np.arange(20000) / FS
    x = np.sin(2 * math.pi * 3000 * t) + np.sin(2 * math.pi * 500 * t)
    # The default band (1-20 kHz) passes the 3 kHz tone and not the 500 Hz one; at 20 kHz
    # its top is cut to 0.45 fs = 9 kHz.
    env = envelope(x, FS)
    assert np.std(env[2000:-2000]) < 0.02 and np.mean(env[2000:-2000]) == pytest.approx(
        1.0, abs=0.02)
    assert envelope(x, FS, band=(200.0, 900.0))[2000:-2000].mean() == pytest.approx(1.0,
                                                                                   abs=0.02)
    assert analysis._band(FS, DEFAULT_BAND) == (1000.0, 9000.0)
    assert analysis._band(48000.0, DEFAULT_BAND) == (1000.0, 20000.0)
    assert analysis._band(FS, (0.5, 5000.0)) == (0.5, 5000.0)          # below 1 Hz is fine
    for bad in ((9000.0, 12000.0), (0.0, 5000.0), (3000.0, 3000.0)):
        with pytest.raises(ValueError, match=r"band .* Hz is empty at fs = 20000 Hz"):
            analysis._band(FS, bad)


def test_a_lower_order_filter_leaks_more_of_an_out_of_band_tone():
    t = np.arange(20000) / FS
    x = np.sin(2 * math.pi * 700 * t)        # below the 1 kHz band edge
    leak = [envelope(x, FS, order=k)[2000:-2000].mean() for k in (2, 4)]
    assert leak[0] > 1.5 * leak[1] > 0


def test_the_envelope_spectrum_reads_the_modulation_on_its_padded_grid():
    _, x = am(fm=100.0, depth=0.5)
    spec = envelope_spectrum(x, FS)
    assert np.allclose(np.diff(spec.freqs[:3]), FS / (8 * 20000))       # padded 8 times
    assert line_frequency(spec, 100.0) == pytest.approx(100.0, abs=1e-9)
    assert line_amplitude(spec, 100.0) == pytest.approx(0.5, rel=0.01)
    assert spec.amplitude[0] == pytest.approx(0.0, abs=1e-3)           # the mean removed
    coarse = envelope_spectrum(x, FS, pad=2)
    assert np.allclose(np.diff(coarse.freqs[:3]), FS / (2 * 20000))


def flat(step=0.5, top=100.0):
    f = np.arange(0.0, top + step / 2, step)
    return f, np.ones_like(f)


def test_window_amplitude_and_frequency_include_both_ends():
    f, a = flat()
    a[f == 52.0] = 7.0
    a[f == 48.0] = 6.0
    spec = Spectrum(f, a)
    wf, wa = spec.window(48.0, 52.0)
    assert wf[0] == 48.0 and wf[-1] == 52.0 and wa.size == 9
    assert line_amplitude(spec, 50.0) == 7.0 and line_frequency(spec, 50.0) == 52.0
    assert line_amplitude(spec, 50.0, tol=1.9) == 1.0
    assert line_amplitude(spec, 49.0, tol=1.0) == 6.0 and line_frequency(spec, 49.0,
                                                                         tol=1.0) == 48.0
    assert line_amplitude(Spectrum(f, a), 500.0) == 0.0          # nothing within tol


def test_line_snr_is_over_the_median_within_the_half_width():
    f, a = flat()
    d = np.abs(f - 50.0)
    a[d > 25.0] = 100.0                    # beyond +-25 Hz: never part of the floor
    a[f == 50.0] = 40.0
    a[(d > 0) & (d <= 3.0)] = 30.0         # the line's skirt: left out
    assert line_snr(Spectrum(f, a), 50.0) == pytest.approx(20 * math.log10(40.0), abs=1e-12)
    # A spectrum with no bin within tol of the line (too coarse) gives no line, not an error.
    coarse = Spectrum(np.arange(0.0, 100.0, 6.0), np.ones(17))
    assert line_snr(coarse, 50.0, tol=1.0) == pytest.approx(-6000.0)
    # A floor of zeros does not divide by zero.
    assert line_snr(Spectrum(f, np.where(f == 50.0, 1.0, 0.0)), 50.0) == pytest.approx(6000.0)


def test_a_floor_that_depends_on_the_edges_moves_when_they_do():
    f, a = flat()
    d = np.abs(f - 50.0)
    a[(d > 3.0) & (d < 25.0)] = 1.0
    a[(d == 3.0) | (d == 25.0)] = 9.0
    a[(d > 3.0) & (d < 25.0) & (np.arange(f.size) % 2 == 0)] = 9.0
    a[f == 50.0] = 90.0
    spec = Spectrum(f, a)
    both = a[(d > 3.0) & (d <= 25.0)]
    assert line_snr(spec, 50.0) == pytest.approx(20 * math.log10(90.0 / np.median(both)))
    inner = a[(d > 2.0) & (d <= 25.0)]
    assert line_snr(spec, 50.0, exclude=2.0) == pytest.approx(
        20 * math.log10(90.0 / np.median(inner)))
    assert np.median(both) != np.median(a[(d > 3.0) & (d < 25.0)])
    assert np.median(both) != np.median(a[(d >= 3.0) & (d <= 25.0)])


def test_peak_near_is_exact_for_a_parabola_and_guards_its_edges():
    k = np.arange(40, dtype=float)
    r = 5.0 - (k - 10.3) ** 2
    assert analysis._peak_near(r, 11.0, 2) == pytest.approx(10.3, abs=1e-12)
    assert analysis._peak_near(r, 9.0, 2) == pytest.approx(10.3, abs=1e-12)
    assert analysis._peak_near(np.ones(40), 10.0, 2) == 8.0       # flat: den = 0, no shift
    assert analysis._peak_near(r, 1.0, 0.0) is None                 # the window is empty
    assert analysis._peak_near(r, 38.5, 0.2) is None                # past the last interior
    r2 = -(k - 1.2) ** 2
    assert analysis._peak_near(r2, 0.0, 3) == pytest.approx(1.2, abs=1e-12)   # lag 0 excluded
    # Lag 0 is never the peak, even where it is the largest value (an autocorrelation's).
    assert analysis._peak_near(10.0 - k, 1.0, 2) == 1.0


def impact_train(period_s, seconds=2.0, fs=FS, mod_hz=0.0, depth=0.0, ring=2500.0, ramp=0.0,
                 crest=0.0, keep=None):
    n = int(seconds * fs)
    env = np.zeros(n)
    tt = np.arange(200) / fs
    k = 0
    while True:
        t0 = k * period_s
        i = int(math.ceil(t0 * fs))
        if i + 200 >= n:
            break
        frac = i / fs - t0
        amp = 1.0 + depth * math.cos(2 * math.pi * (mod_hz * t0 - crest)) + ramp * (
            t0 / seconds - 0.5)
        if keep is not None and not keep(t0):
            amp = 0.0
        env[i:i + 200] += amp * np.exp(-(tt + frac) * ring)
        k += 1
    return env, k


@pytest.mark.parametrize("period", [1.0 / 161.37, 1.0 / 87.9])
def test_the_autocorrelation_period_of_a_train_between_samples(period):
    env, _ = impact_train(period)
    assert autocorrelation_period(env, FS) == pytest.approx(period, rel=2e-4)
    # Modulated at the shaft rate, whose multiples of the period peak highest.
    env, _ = impact_train(period, mod_hz=25.0, depth=0.6)
    assert autocorrelation_period(env, FS) == pytest.approx(period, rel=2e-4)


def test_the_period_search_starts_past_min_period_and_ends_at_max_period():
    period = 1.0 / 161.37
    env, _ = impact_train(period)
    # Starting past the first period, the first prominent peak is the second multiple,
    # and the fit through the origin then calls it the period.
    assert autocorrelation_period(env, FS, min_period=1.5 * period) == pytest.approx(
        2 * period, rel=2e-4)
    with pytest.raises(ValueError, match="no autocorrelation peak with prominence >= 0.03"):
        autocorrelation_period(env, FS, max_period=0.9 * period)
    with pytest.raises(ValueError, match="no autocorrelation peak with prominence >= 2"):
        autocorrelation_period(env, FS, prominence=2.0)
    with pytest.raises(ValueError, match="record too short"):
        autocorrelation_period(env[:40], FS)
    assert autocorrelation_period(env, FS, max_period=1.2 * period) == pytest.approx(
        period, rel=2e-3)


def test_impact_modulation_finds_the_rate_and_depth_of_the_amplitudes():
    period = 1.0 / 161.37
    env, count = impact_train(period, seconds=4.0, mod_hz=25.0, depth=0.5)
    m = impact_modulation(env, FS, period)
    assert m.frequency == pytest.approx(25.0, abs=0.2)
    # Eight phase bins of a cosine whose crest falls on a bin edge (phase 0 at t = 0)
    # keep sin(pi/4)/(pi/4) of its depth.
    assert m.depth == pytest.approx(0.5 * math.sin(math.pi / 4) / (math.pi / 4), abs=0.01)
    assert m.impacts == count - 1           # the first, at sample 0, has no rise: no peak
    # fmin passes over lower peaks: a slow modulation below it is not the answer.
    env2, _ = impact_train(period, seconds=4.0, mod_hz=3.0, depth=0.5)
    assert impact_modulation(env2, FS, period).frequency == pytest.approx(3.0, abs=0.2)
    assert impact_modulation(env2, FS, period, fmin=5.0).frequency >= 5.0
    assert impact_modulation(env, FS, period, bins=2).depth < m.depth
    with pytest.raises(ValueError, match="only 15 impacts found"):
        impact_modulation(env[:int(15.5 * period * FS)], FS, period)


def test_the_cached_window_is_read_only_and_the_hann_window():
    win = analysis._hann(64)
    np.testing.assert_array_equal(win, np.hanning(64))
    assert analysis._hann(64) is win
    with pytest.raises(ValueError):
        win[0] = 1.0                      # a caller cannot spoil the next caller's window


def test_the_shortest_record_the_period_search_takes():
    env, _ = impact_train(1.0 / 161.37)
    # lags 10 (0.5 ms at 20 kHz) to a quarter of the record: 52 samples give three.
    with pytest.raises(ValueError, match="no autocorrelation peak"):
        autocorrelation_period(env[:52], FS)
    with pytest.raises(ValueError, match="record too short"):
        autocorrelation_period(env[:51], FS)


def test_sixteen_impacts_are_enough_for_the_modulation():
    period = 1.0 / 161.37
    env, _ = impact_train(period, seconds=1.0, mod_hz=25.0, depth=0.5)
    m = impact_modulation(env[:int(16.5 * period * FS)], FS, period)   # 17 impacts, 16 peaks
    assert m.impacts == 16


def test_a_dc_offset_does_not_move_the_period():
    period = 1.0 / 161.37
    env, _ = impact_train(period)
    assert autocorrelation_period(env + 5.0, FS) == pytest.approx(
        autocorrelation_period(env, FS), rel=1e-9)


def test_the_amplitude_series_mean_is_removed_before_its_spectrum():
    # One second of impacts, a 10 % modulation at 25 Hz: with its mean left in, the
    # series' DC line would spill past 1 Hz and outweigh it.
    period = 1.0 / 161.37
    env, _ = impact_train(period, seconds=1.0, mod_hz=25.0, depth=0.1)
    assert impact_modulation(env, FS, period).frequency == pytest.approx(25.0, abs=0.5)


def test_fmin_of_1_hz_keeps_a_slow_drift_out_and_a_slow_modulation_in():
    period = 1.0 / 161.37
    drift, _ = impact_train(period, seconds=4.0, ramp=0.6)       # amplitudes drift up
    assert impact_modulation(drift, FS, period, fmin=0.0).frequency < 1.0
    assert impact_modulation(drift, FS, period).frequency >= 1.0
    slow, _ = impact_train(period, seconds=4.0, mod_hz=1.5, depth=0.5)
    assert impact_modulation(slow, FS, period).frequency == pytest.approx(1.5, abs=0.1)


def test_a_modulation_is_a_frozen_value():
    m = analysis.Modulation(25.0, 0.5, 100)
    with pytest.raises(AttributeError):
        m.depth = 0.0


def test_a_huge_offset_costs_the_envelope_only_its_own_rounding():
    # The mean comes off before the filter: with an offset of 1e9 the input keeps
    # about 1e-7 of resolution, and the envelope stays within that.
    _, x = am()
    err = np.max(np.abs(envelope(x + 1e9, FS) - envelope(x, FS)))
    assert err < 3e-7


def test_the_floor_reaches_exactly_the_half_width():
    f, a = flat()
    d = np.abs(f - 50.0)
    # Between 3 and 24 Hz, 1 and 9 alternate (42 of each: median 5); at 24.5 and 25 Hz,
    # four 9s (the median is 9 with them); from 25.5 Hz on, 1s (the median 5 with four).
    ring = (d > 3.0) & (d <= 24.0)
    a[ring] = np.where((d[ring] * 2).astype(int) % 2 == 0, 1.0, 9.0)
    a[(d > 24.0) & (d <= 25.0)] = 9.0
    a[d > 25.0] = 1.0
    a[f == 50.0] = 90.0
    assert (a[ring] == 1.0).sum() == (a[ring] == 9.0).sum() == 42
    spec = Spectrum(f, a)
    assert line_snr(spec, 50.0) == pytest.approx(20 * math.log10(90.0 / 9.0))
    assert line_snr(spec, 50.0, half_width=24.0) == pytest.approx(20 * math.log10(90.0 / 5.0))
    assert line_snr(spec, 50.0, half_width=26.0) == pytest.approx(20 * math.log10(90.0 / 5.0))


def test_peak_near_looks_within_its_window_up_to_the_last_interior_lag():
    k = np.arange(40, dtype=float)
    assert analysis._peak_near(k.copy(), 38.0, 1) == 38.0      # rising to the end: lag 38
    assert analysis._peak_near(k.copy(), 37.0, 1) == 38.0
    r = np.where(k == 13, 5.0, -np.abs(k - 10.0))             # a higher value past the window
    assert analysis._peak_near(r, 10.0, 2) == pytest.approx(10.0)


def test_empty_phase_bins_are_left_out_without_a_warning():
    period = 1.0 / 161.37
    env, _ = impact_train(period, seconds=1.0, mod_hz=25.0, depth=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = impact_modulation(env, FS, period, bins=512)    # 160 impacts in 512 bins
    assert 0.3 < m.depth < 0.7


def test_a_spectrum_is_a_frozen_value():
    spec = Spectrum(np.zeros(3), np.zeros(3))
    with pytest.raises(AttributeError):
        spec.freqs = np.ones(3)


def test_the_documented_defaults_order_4_and_2_hz():
    _, x = am()
    np.testing.assert_array_equal(envelope(x, FS), envelope(x, FS, order=4))
    f, a = flat()
    a[f == 52.0] = 7.0                    # 2 Hz off: a line's
    a[f == 52.5] = 8.0                    # 2.5 Hz off: not
    spec = Spectrum(f, a)
    assert line_amplitude(spec, 50.0) == 7.0 and line_frequency(spec, 50.0) == 52.0
    assert line_snr(spec, 50.0) == pytest.approx(20 * math.log10(7.0))


def test_the_exclusion_is_3_hz_either_side():
    f, a = flat()
    d = np.abs(f - 50.0)
    far = (d > 4.0) & (d <= 25.0)         # 84 points: 42 ones and 42 nines (median 5)
    a[far] = np.where((d[far] * 2).astype(int) % 2 == 0, 1.0, 9.0)
    a[(d > 3.0) & (d <= 4.0)] = 9.0       # four more nines (median 9)
    a[d <= 3.0] = 50.0
    a[f == 50.0] = 90.0
    assert line_snr(Spectrum(f, a), 50.0) == pytest.approx(20 * math.log10(90.0 / 9.0))
    assert line_snr(Spectrum(f, a), 50.0, exclude=4.0) == pytest.approx(
        20 * math.log10(90.0 / 5.0))


def test_the_autocorrelation_is_linear_not_circular():
    # Impacts only in the first and the last 10 % of the record: a circular
    # autocorrelation would pair the last with the first across the wrap, at lags
    # unrelated to the period.
    period = 1.0 / 161.37
    env, _ = impact_train(period, keep=lambda t: t < 0.2 or t > 1.8)
    assert autocorrelation_period(env, FS) == pytest.approx(period, rel=1e-3)


def test_prominence_is_a_share_of_the_zero_lag_value():
    period = 1.0 / 161.37
    env, _ = impact_train(period)
    e = env - env.mean()
    r = np.correlate(e, e, mode="full")[e.size - 1:]
    r = r / r[0]
    lo, hi = 10, e.size // 4
    _, props = signal.find_peaks(r[lo:hi], prominence=0.0)
    top = props["prominences"].max()
    assert top > 0.03
    assert autocorrelation_period(env, FS, prominence=0.99 * top) == pytest.approx(
        period, rel=2e-3)
    with pytest.raises(ValueError, match="no autocorrelation peak"):
        autocorrelation_period(env, FS, prominence=1.01 * top)


def test_impacts_are_peaks_at_least_0_7_periods_apart():
    # A ripple on the decays makes local maxima inside each impact: only one per
    # impact counts.
    period = 1.0 / 161.37
    env, count = impact_train(period, seconds=1.0, mod_hz=25.0, depth=0.5)
    t = np.arange(env.size) / FS
    rippled = env + 0.02 * (1 + np.sin(2 * math.pi * 3000.0 * t))
    # (a few ripple crests at the record's ends, past the first and last impacts, count
    # too; without the distance rule there would be thousands)
    assert count - 1 <= impact_modulation(rippled, FS, period).impacts <= count + 4


def test_a_crest_inside_the_last_phase_bin_is_measured_there():
    # The crest in the middle of the eighth bin: that bin alone holds the maximum, and
    # a bin's mean keeps sin(pi/8)/(pi/8) of a cosine centred in it.
    period = 1.0 / 161.37
    env, _ = impact_train(period, seconds=4.0, mod_hz=25.0, depth=0.5, crest=15 / 16)
    m = impact_modulation(env, FS, period)
    assert m.depth == pytest.approx(0.5 * math.sin(math.pi / 8) / (math.pi / 8), abs=0.01)
