"""Bearing kinematics: model.md's Table 1 (corrected) and its bug signatures."""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics.kinematics import (cage_ratio, characteristic_frequencies,
                                                frequency_ratios)

from conftest import paper_config, simulate

D, d, NB = 0.052, 0.0119, 8


def test_table1_ratios_exact():
    r = frequency_ratios(D, d, NB, 0.0)
    # Exact closed forms with d/D = 11.9/52, checked to 1e-4 relative against model.md.
    for value, expected in ((r.bpfo, 3.0846), (r.bpfi, 4.9154), (r.ftf, 0.38558),
                            (r.bsf, 2.0705)):
        assert value == pytest.approx(expected, rel=1e-4)
    assert r.bpfo + r.bpfi == pytest.approx(NB)           # N_b f_R in total
    assert r.bpfo == pytest.approx(NB * r.ftf)            # BPFO = N_b FTF


def test_frequencies_at_300_rad_s():
    f = characteristic_frequencies(300.0, D, d, NB, 0.0)
    assert f.shaft == pytest.approx(47.746, abs=5e-4)
    expected = dict(ftf=18.410, bpfo=147.280, bpfi=234.692, bsf=98.857, two_bsf=197.713)
    for name, hz in expected.items():
        assert f.as_dict()[name] == pytest.approx(hz, abs=1e-3), name
    assert 1.0 / f.bpfi == pytest.approx(4.2609e-3, rel=1e-4)


def test_bug_signatures_are_not_reproduced():
    # model.md: 212.84 Hz means D = 104 mm, 190.99 Hz means w_c = w/2.
    wrong_d = characteristic_frequencies(300.0, 2 * D, d, NB, 0.0).bpfi
    assert wrong_d == pytest.approx(212.84, abs=0.01)
    assert characteristic_frequencies(300.0, D, d, NB, 0.0).bpfi != pytest.approx(wrong_d,
                                                                                 abs=1)
    assert cage_ratio(D, d, 0.0) != pytest.approx(0.5)


def test_contact_angle_enters_through_cos():
    a = math.radians(15)
    r = frequency_ratios(D, d, NB, a)
    x = d / D * math.cos(a)
    assert r.bpfi == pytest.approx(NB / 2 * (1 + x))
    assert r.bsf == pytest.approx(D / (2 * d) * (1 - x * x))
    # The cage ratio the kernel turns the cage with is the same FTF / f_R.
    assert cage_ratio(D, d, a) == pytest.approx(0.5 * (1 - x), rel=1e-12) == r.ftf
    assert cage_ratio(D, d, a) > cage_ratio(D, d, 0.0)


def test_frequencies_are_values():
    r = frequency_ratios(D, d, NB, 0.0)
    with pytest.raises(AttributeError):
        r.bpfi = 1.0
    assert r.scaled(2.0).as_dict() == {k: 2.0 * v for k, v in r.as_dict().items()}


def test_simulated_cage_turns_at_ftf():
    """The kernel's integrated cage angle advances at FTF, same sense as the shaft."""
    _, data = simulate(paper_config(), 0.2, settle=0.0)
    cage = np.unwrap(data["cage/angle"])
    shaft = data["shaft/angle"]
    ratio = (cage[-1] - cage[0]) / (shaft[-1] - shaft[0])
    assert ratio == pytest.approx(frequency_ratios(D, d, NB, 0.0).ftf, rel=1e-10)
    assert (shaft[-1] - shaft[0]) == pytest.approx(300.0 * (data["t"][-1] - data["t"][0]),
                                                  rel=1e-12)
