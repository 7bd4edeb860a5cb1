"""The diagnosability grader's documented thresholds, each just inside and just outside.

Y needs the fundamental at ``Y_FUNDAMENTAL`` dB or more and a supporting line (a
harmonic or a sideband) at ``SUPPORT`` dB; P, any of the fundamental and its
harmonics at ``P_LINE`` dB. The spectra here are a flat floor of 1 with single
lines of chosen heights, so each line's SNR is exactly what it is set to.
"""

import numpy as np
import pytest

from bearing_sim_ros.diagnosis.diagnosability import methods
from bearing_sim_ros.dsp.analysis import Spectrum
from bearing_sim_ros.physics.kinematics import Frequencies

F = Frequencies(shaft=30.0, ftf=12.0, bpfo=100.0, bpfi=160.0, bsf=70.0)
EPS = 0.05    # dB


def spectrum(lines: dict) -> Spectrum:
    f = np.arange(0.0, 1000.0, 0.25)
    a = np.ones_like(f)
    for freq, db in lines.items():
        a[int(round(freq / 0.25))] = 10 ** (db / 20)
    return Spectrum(f, a)


def grade(family, lines):
    return methods.grade(spectrum(lines), family, F)


def test_the_snr_is_the_line_over_the_floor():
    g = grade("outer", {100.0: 12.0, 200.0: 8.0, 300.0: 3.0})
    assert g.fundamental == pytest.approx(12.0) and g.support == pytest.approx(8.0)


@pytest.mark.parametrize("delta, expect", [(+EPS, "Y"), (-EPS, "N")])
def test_the_fundamental_for_y(delta, expect):
    # The support is there; the fundamental decides (and alone stays under P_LINE).
    g = grade("outer", {100.0: methods.Y_FUNDAMENTAL + delta, 200.0: methods.SUPPORT + 1.0})
    assert g.grade == expect, g


@pytest.mark.parametrize("delta, expect", [(+EPS, "Y"), (-EPS, "P")])
def test_the_supporting_harmonic_for_y(delta, expect):
    g = grade("outer", {100.0: 12.0, 200.0: methods.SUPPORT + delta})
    assert g.grade == expect, g


@pytest.mark.parametrize("delta, expect", [(+EPS, "Y"), (-EPS, "P")])
def test_a_sideband_supports_too(delta, expect):
    # Inner race: BPFI +- the shaft frequency; harmonics kept low.
    g = grade("inner", {160.0: 12.0, 190.0: methods.SUPPORT + delta, 320.0: 2.0})
    assert g.grade == expect, g


@pytest.mark.parametrize("delta, expect", [(+EPS, "P"), (-EPS, "N")])
def test_any_harmonic_for_p(delta, expect):
    # A fundamental too weak for Y, a second harmonic at the P threshold.
    g = grade("ball", {140.0: 5.0, 280.0: methods.P_LINE + delta})
    assert g.grade == expect, g


def test_a_sideband_alone_makes_no_p():
    g = grade("inner", {160.0: 5.0, 130.0: methods.P_LINE + 3.0})
    assert g.grade == "N", g
