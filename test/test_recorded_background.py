"""``background.recording``: a healthy recording played at the sensor, in the shaft's order.

The mechanism: a shaft-synchronous tone recorded at one speed plays at the same
order at another; the loop wraps without a step and keeps a noise recording's
power through the fade; a run does not depend on its blocks; the rig's fault
still arrives on top; bad recordings are refused naming the key.
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics.recorded_background import CROSSFADE, RecordedBackground, loop_buffer
from bearing_sim_ros.rig.config import ConfigError, load_config
from bearing_sim_ros.rig.session import Session, concatenate

from conftest import ROOT

PRESET = ROOT / "config" / "cwru_realistic_12k.yaml"


def test_a_shaft_line_plays_at_its_order_at_any_speed():
    fs, w_rec, k = 12000.0, 180.0, 7.0
    t = np.arange(int(20 * fs)) / fs
    rec = np.cos(k * w_rec * t)                         # the 7x line of the recording's shaft
    bg = RecordedBackground(rec, fs, w_rec, 48000.0)
    for w_rig in (120.0, 180.0, 250.0):                 # slower, the same, faster
        theta = w_rig * np.arange(48000 * 2) / 48000.0 + 20.0   # 2 s, past the loop's fade
        got = bg.at(theta)
        np.testing.assert_allclose(got, np.cos(k * theta), atol=2e-3)


def test_the_loop_wraps_without_a_step_and_keeps_the_power():
    rng = np.random.default_rng(4)
    fade = 400
    x = rng.standard_normal(20000)
    z = loop_buffer(x, fade)
    assert z.size == x.size - fade
    steps = np.abs(np.diff(np.concatenate([z, z[:1]])))
    assert steps[-1] < 5 * np.median(steps)             # the wrap is no bigger than a step
    # Equal power: the faded samples' variance is the signal's (a thousand recordings).
    heads = np.array([loop_buffer(rng.standard_normal(4 * fade), fade)[:fade]
                      for _ in range(1000)])
    assert np.var(heads) == pytest.approx(1.0, rel=0.03)
    # A tone that does not fit the loop: the value crosses the wrap continuously too.
    tone = loop_buffer(np.sin(2 * np.pi * 0.0123 * np.arange(20000)), fade)
    assert abs(tone[0] - tone[-1]) < 0.2


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A healthy 'recording' of 1.3 s at 24 kHz (NPZ), with a 5x line and noise."""
    rng = np.random.default_rng(9)
    fs, w = 24000.0, 175.0
    t = np.arange(int(1.3 * fs)) / fs
    x = 0.3 * np.cos(5 * w * t) + 0.2 * rng.standard_normal(t.size)
    path = tmp_path_factory.mktemp("rec") / "healthy.npz"
    np.savez(path, signal=x, sample_rate=fs)
    return path, x, w


def run(overrides, seconds=2.0):
    s = Session(load_config(PRESET, overrides))
    return concatenate(s.run(seconds))


def test_the_rig_plays_the_recording_and_its_fault_on_top(recording):
    path, x, w = recording
    keys = {"background.recording": str(path), "background.recording_speed": w,
            "sensor.noise_stddev": 0.0, "fault.type": "none", "speed.initial": w}
    healthy = run(keys)
    y = healthy["right/accel"][2400:, 1]
    # The recording's level (0.3 / sqrt 2 line and 0.2 noise, within the DAQ's band) ...
    assert np.std(y) == pytest.approx(math.hypot(0.3 / math.sqrt(2), 0.2 * math.sqrt(0.4)),
                                      rel=0.15)
    # ... its 5x line at 5x of the rig's shaft, looped past 1.3 s without a gap ...
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, 1 / 12000.0)
    assert abs(f[np.argmax(spec)] - 5 * w / (2 * math.pi)) < 1.0
    # ... on the drive-end sensor only, and the synthetic background off.
    assert np.std(healthy["left/accel"][2400:, 1]) < 0.05 * np.std(y)
    faulty = run({**keys, "fault.type": "outer", "fault.diameter": 5.334e-4,
                  "fault.start_angle": 4.71238898})
    from scipy import stats
    z = faulty["right/accel"][2400:, 1]
    assert stats.kurtosis(z) > stats.kurtosis(y) + 1.0          # the impacts come through


def test_a_run_with_a_recording_does_not_depend_on_its_blocks(recording):
    path, _, w = recording
    keys = {"background.recording": str(path), "background.recording_speed": w,
            "fault.type": "inner"}
    a = run({**keys, "sampling.block_rate": 50.0}, 1.0)["right/accel"]
    b = run({**keys, "sampling.block_rate": 40.0}, 1.0)["right/accel"]
    n = min(len(a), len(b))
    np.testing.assert_array_equal(a[:n], b[:n])


def test_bad_recordings_are_refused_naming_the_key(tmp_path, recording):
    with pytest.raises(ConfigError, match=r"background.recording = '.*nothing.npz'.*no such file"):
        Session(load_config(PRESET, {"background.recording": str(tmp_path / "nothing.npz")}))
    path, _, _ = recording
    with pytest.raises(ConfigError, match="give the shaft speed"):
        Session(load_config(PRESET, {"background.recording": str(path)}))
    cwru = ROOT.parent / "shared" / "data" / "cwru" / "12k_Drive_End_IR007_0_105.mat"
    if cwru.exists():
        with pytest.raises(ConfigError, match="a inner 0.007 in record; the background must"):
            Session(load_config(PRESET, {"background.recording": str(cwru)}))


def test_the_crossfade_is_documented_length():
    assert CROSSFADE == 0.05
