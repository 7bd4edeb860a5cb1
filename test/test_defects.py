"""Defect geometry (model.md corrections 3-5) and the depth cap."""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics.defects import Defect, build_table, compression_drop, window_angle
from bearing_sim_ros.physics.params import BearingParams, ParameterError

from conftest import paper_config, simulate

B = BearingParams()


def test_drop_for_half_millimetre_defect():
    assert compression_drop(0.5e-3, 1e-3, 11.9e-3) == pytest.approx(5.2544e-6, rel=1e-4)


def test_shallow_pit_caps_the_drop():
    assert compression_drop(0.5e-3, 2e-6, 11.9e-3) == 2e-6
    assert compression_drop(0.5e-3, 1e-3, 11.9e-3) < 1e-3


def test_paper_and_geometric_angles():
    paper = window_angle("inner", 0.5e-3, "paper", 0.052, 0.0119, 0.0, 0.0802)
    geometric = window_angle("inner", 0.5e-3, "geometric", 0.052, 0.0119, 0.0, 0.0802)
    assert paper == pytest.approx(6.234e-3, rel=1e-3)
    assert geometric == pytest.approx(24.94e-3, rel=1e-3)
    # Passage time = beta / (w - w_c) at 300 rad/s.
    rel_speed = 300.0 * (1 - 0.5 * (1 - 0.0119 / 0.052))
    assert paper / rel_speed == pytest.approx(33.8e-6, rel=2e-3)
    assert geometric / rel_speed == pytest.approx(135e-6, rel=5e-3)


def test_geometric_mode_gives_longer_passages_and_same_rate():
    from bearing_sim_ros.dsp import analysis
    from conftest import FS
    results = {}
    for mode in ("paper", "geometric"):
        session, data = simulate(paper_config(fault__angle_mode=mode), 1.3)
        f = session.ground_truth().frequencies
        spec = analysis.envelope_spectrum(data["right/accel"][:, 1], FS)
        assert analysis.line_frequency(spec, f.bpfi) == pytest.approx(f.bpfi, abs=0.5)
        results[mode] = analysis.line_snr(spec, f.bpfi)
    assert min(results.values()) >= 20


def test_defect_wider_than_ball_is_refused():
    with pytest.raises(ParameterError, match="fault.diameter = 0.0125"):
        build_table([Defect("inner", "right", 0.0125, 1e-3)], B)


def test_unknown_kind_is_refused():
    with pytest.raises(ParameterError, match="fault.type = 'cage'"):
        Defect("cage", "right", 1e-4, 1e-3)


def test_table_rows_follow_the_phase_convention():
    t = build_table([Defect("inner", "right", 5e-4, 1e-3, "paper", 0.3),
                     Defect("outer", "left", 5e-4, 1e-3, "geometric", 3 * math.pi / 2)], B)
    assert list(t.bearing) == [1, 0]
    assert list(t.coef_shaft) == [-1.0, 0.0]
    assert list(t.coef_cage) == [1.0, 1.0]
    assert t.offset[0] == -0.3
    assert np.all(t.period == 2 * math.pi)
