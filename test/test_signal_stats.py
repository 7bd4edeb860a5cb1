"""The statistics the rig is held to against real records, on signals whose values are known."""

import numpy as np
import pytest

from bearing_sim_ros.diagnosis.signal_stats import (BANDS, G, SignalStats, class_medians,
                                                    format_table, signal_stats)


def test_a_sine_has_its_rms_its_kurtosis_and_its_band():
    fs, a = 12000.0, 2.0
    t = np.arange(120000) / fs
    st = signal_stats(a * np.sin(2 * np.pi * 1500.0 * t) + 0.3, fs)   # an offset is removed
    assert st.rms_g == pytest.approx(a / np.sqrt(2) / G, rel=1e-6)
    assert st.kurtosis == pytest.approx(-1.5, abs=1e-6)               # a sine's excess kurtosis
    assert st.share(1000.0, 2000.0) > 0.9999
    assert sum(st.shares) == pytest.approx(1.0, abs=1e-12)


def test_white_noise_spreads_by_bandwidth_and_is_not_impulsive():
    x = np.random.default_rng(7).normal(size=240000)
    st = signal_stats(x, 12000.0)
    widths = np.array([hi - lo for lo, hi in BANDS]) / 6000.0
    assert np.allclose(st.shares, widths, atol=0.01)
    assert abs(st.kurtosis) < 0.05
    assert st.rms_g == pytest.approx(1.0 / G, rel=0.01)


def test_impacts_raise_the_kurtosis():
    x = np.random.default_rng(1).normal(scale=0.1, size=120000)
    x[::1200] += 20.0                        # an impact every 0.1 s
    assert signal_stats(x, 12000.0).kurtosis > 50


def test_a_48k_record_is_decimated_to_12k_first():
    t48 = np.arange(480000) / 48000.0
    tone = np.sin(2 * np.pi * 2500.0 * t48) + 0.5 * np.sin(2 * np.pi * 15000.0 * t48)
    st = signal_stats(tone, 48000.0)        # 15 kHz is above 6 kHz: filtered out, not folded
    ref = signal_stats(np.sin(2 * np.pi * 2500.0 * t48[::4]), 12000.0)
    assert st.rms_g == pytest.approx(ref.rms_g, rel=1e-3)
    assert st.share(2000.0, 3000.0) > 0.999
    with pytest.raises(ValueError, match="whole multiple of 12000"):
        signal_stats(tone, 44100.0)


def test_class_medians_and_the_table():
    a = SignalStats(1.0, 2.0, (0.5, 0.5, 0, 0, 0, 0))
    b = SignalStats(3.0, 4.0, (0.1, 0.9, 0, 0, 0, 0))
    c = SignalStats(2.0, 9.0, (0.2, 0.8, 0, 0, 0, 0))
    med = class_medians([("x", a), ("x", b), ("x", c), ("none", a)])
    assert med["x"] == SignalStats(2.0, 4.0, (0.2, 0.8, 0, 0, 0, 0))
    text = format_table(med, {"x": a})
    assert text.splitlines()[1].startswith("none") and "2.000 / 1.000" in text
