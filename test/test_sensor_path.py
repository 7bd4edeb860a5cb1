"""The sensor path: mount resonance, DAQ anti-aliasing, clipping, quantisation, slip."""

import numpy as np
import pytest

from bearing_sim_ros.physics.kinematics import cage_ratio
from bearing_sim_ros.rig.session import concatenate, Session

from conftest import paper_config, simulate


def peak_frequency(x, fs, lo, hi):
    win = np.hanning(x.size)
    a = np.abs(np.fft.rfft((x - x.mean()) * win))
    f = np.fft.rfftfreq(x.size, 1 / fs)
    sel = (f > lo) & (f < hi)
    return f[sel][np.argmax(a[sel])], a, f


@pytest.mark.parametrize("f_mount", [4000.0, 9000.0])
def test_impacts_ring_at_the_mount_resonance(f_mount):
    _, rigid = simulate(paper_config(), 1.3)
    _, mounted = simulate(paper_config(sensor__mount_frequency=f_mount,
                                       sensor__mount_damping=0.02), 1.3)
    x = mounted["right/accel"][:, 1]
    fpk, a, f = peak_frequency(x, 48000, 1500, 20000)
    assert fpk == pytest.approx(f_mount, rel=0.03)
    _, a_rigid, _ = peak_frequency(rigid["right/accel"][:, 1], 48000, 1500, 20000)
    band = (f > 0.95 * f_mount) & (f < 1.05 * f_mount)
    assert a[band].max() > 10 * a_rigid[band].max()     # a resonance, not a line of the rig
    # The mount is a sensor: the journal itself is unchanged.
    assert np.array_equal(mounted["right/velocity"], rigid["right/velocity"])


def test_oversampled_daq_removes_aliases():
    """At 12 kHz, the in-band spectrum matches a 48 kHz reference only when anti-aliased."""
    fs = 12000
    _, pointwise = simulate(paper_config(sampling__rate=fs, sampling__block_rate=50.0), 1.3)
    _, daq = simulate(paper_config(sampling__rate=fs, sampling__block_rate=50.0,
                                   sampling__oversample=4), 1.3)
    _, reference = simulate(paper_config(), 1.3)          # the same run at 48 kHz

    def band_power(x, rate, lo=2000.0, hi=4000.0):
        a = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size))) ** 2 / x.size
        f = np.fft.rfftfreq(x.size, 1 / rate)
        return a[(f > lo) & (f < hi)].sum() / rate

    ref = band_power(reference["right/accel"][:, 1], 48000)
    assert band_power(daq["right/accel"][:, 1], fs) / ref == pytest.approx(1.0, abs=0.1)
    # Pointwise sampling folds the impacts' content above 6 kHz into the band.
    assert band_power(pointwise["right/accel"][:, 1], fs) / ref > 1.5
    assert pointwise["t"].size == daq["t"].size == int(1.0 * fs)


def test_clipping_and_quantisation():
    session, data = simulate(paper_config(sensor__daq_range=0.8, sensor__daq_bits=8), 0.6)
    x = data["right/accel"]
    assert x.max() <= 0.8 and x.min() >= -0.8 and np.isclose(np.abs(x).max(), 0.8)
    step = 2 * 0.8 / 256
    assert np.allclose(x / step, np.round(x / step), atol=1e-9)
    assert session._accel.daq.clipped > 0


def test_daq_bits_need_a_range():
    from bearing_sim_ros.rig.config import ConfigError
    with pytest.raises(ConfigError, match="sensor.daq_bits = 12: needs sensor.daq_range"):
        paper_config(sensor__daq_bits=12)


def test_slip_jitters_the_cage_around_its_kinematic_speed():
    cfg = paper_config(bearing__slip_stddev=0.015, bearing__slip_correlation_time=0.02,
                       sensor__seed=9)
    session = Session(cfg)
    data = concatenate(session.run(4.0))
    cage = np.unwrap(data["cage/angle"])
    kappa = cage_ratio(0.052, 0.0119, 0.0)
    rate = np.diff(cage) * 48000 / (kappa * 300.0) - 1.0    # relative cage-speed error
    assert np.std(rate) == pytest.approx(0.015, rel=0.25)
    assert abs(np.mean(rate)) < 0.005
    again = concatenate(Session(cfg).run(4.0))
    assert np.array_equal(again["cage/angle"], data["cage/angle"])
    other = concatenate(Session(paper_config(bearing__slip_stddev=0.015, sensor__seed=10))
                        .run(1.0))
    assert not np.array_equal(other["cage/angle"], data["cage/angle"][:48000])
