"""The compiled block filter against scipy's sosfilt, over random cuts, channels and filters."""

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.physics.filters import ar1_block, sosfilt_block

FILTERS = {
    "anti-alias 8th order": signal.butter(8, 2400, fs=48000, output="sos"),
    "band-pass": signal.butter(4, [1000, 20000], btype="bandpass", fs=48000, output="sos"),
    "one section, b2 and a2 nonzero": signal.tf2sos(*signal.bilinear(
        [2 * 0.05 * 6e4, 6e4 ** 2], [1.0, 2 * 0.05 * 6e4, 6e4 ** 2], 96000)),
    "high-pass": signal.cheby1(3, 1.0, 300, btype="highpass", fs=48000, output="sos"),
}


@pytest.mark.parametrize("name", FILTERS)
@pytest.mark.parametrize("channels", [1, 4, 16])
def test_cut_anywhere_it_is_scipys_filter(name, channels):
    sos = FILTERS[name]
    rng = np.random.default_rng(channels)
    x = rng.normal(size=(5000, channels)) * rng.uniform(0.1, 1e3, size=channels)
    zi0 = rng.normal(size=(sos.shape[0], 2, channels))      # a state already running
    expect, zf = signal.sosfilt(sos, x, axis=0, zi=zi0.copy())
    zi = zi0.copy()
    cuts = [0, 1, 2, 17, 960, 961, 3000, 5000]
    got = np.concatenate([sosfilt_block(sos, x[a:b], zi) for a, b in zip(cuts, cuts[1:])])
    scale = np.abs(expect).max(axis=0)
    assert np.all(np.abs(got - expect) <= 1e-12 * scale), name
    assert np.allclose(zi, zf, rtol=1e-12, atol=1e-12 * scale.max())
    # A fresh state from scratch gives the impulse response, sample by sample.
    impulse = np.zeros((64, channels))
    impulse[0] = 1.0
    h = sosfilt_block(sos, impulse, np.zeros((sos.shape[0], 2, channels)))
    assert np.allclose(h, signal.sosfilt(sos, impulse, axis=0), rtol=1e-12, atol=1e-15)


def test_input_is_left_alone_and_views_are_taken():
    sos = FILTERS["anti-alias 8th order"]
    x = np.random.default_rng(0).normal(size=(400, 8))
    before = x.copy()
    zi = np.zeros((sos.shape[0], 2, 4))
    y = sosfilt_block(sos, x[:, ::2], zi)         # a strided view, not a copy
    assert np.array_equal(x, before)
    assert np.allclose(y, signal.sosfilt(sos, x[:, ::2], axis=0), rtol=1e-12, atol=1e-15)


def test_a_state_of_the_wrong_shape_is_refused():
    sos = FILTERS["band-pass"]
    with pytest.raises(ValueError, match=r"x \(10, 3\) and zi \(4, 2, 2\) do not match 4 "
                                         "sections"):
        sosfilt_block(sos, np.zeros((10, 3)), np.zeros((4, 2, 2)))
    with pytest.raises(ValueError, match="do not match"):
        sosfilt_block(sos, np.zeros(10), np.zeros((4, 2, 1)))


@pytest.mark.parametrize("phi", [0.0, 0.5, -0.9, 0.99958, 1.0 - 1e-9])
@pytest.mark.parametrize("channels", [1, 3])
def test_the_first_order_recursion_is_scipys_lfilter_to_the_last_bit(phi, channels):
    """ar1_block is lfilter([1], [1, -phi]) with its state carried, cut anywhere: the same
    numbers exactly (the slip, drift and wander of a run stay what they were)."""
    rng = np.random.default_rng(channels)
    x = rng.normal(size=(4000, channels)) * rng.uniform(1e-6, 1e3, size=channels)
    z0 = rng.normal(size=channels)                     # a process already running
    expect, zf = signal.lfilter([1.0], [1.0, -phi], x, axis=0, zi=z0[None, :].copy())
    z = z0.copy()
    cuts = [0, 1, 2, 17, 960, 961, 3000, 4000]
    got = np.concatenate([ar1_block(phi, x[a:b], z) for a, b in zip(cuts, cuts[1:])])
    assert np.array_equal(got, expect) and np.array_equal(z, zf[0])
    # The recursion itself, from its definition: y[k] = x[k] + phi y[k-1].
    assert np.array_equal(got[0], x[0] + z0)
    assert np.array_equal(got[1:], x[1:] + phi * got[:-1])


def test_a_first_order_state_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match="do not match"):
        ar1_block(0.5, np.zeros((10, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="do not match"):
        ar1_block(0.5, np.zeros(10), np.zeros(1))
