"""model.md, "Other faults": outer race and ball defects; several defects at once."""

import numpy as np
import pytest

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.rig.config import load_config

from conftest import FS, ROOT, paper_config, simulate

OUTER = dict(fault__type="outer", fault__angle_mode="geometric", fault__start_angle=4.71238898)


def spectrum(data, channel="right/accel", axis=1):
    return analysis.envelope_spectrum(data[channel][:, axis], FS)


def amp(spec, f):
    return analysis.line_amplitude(spec, f, tol=0.5)


@pytest.fixture(scope="module")
def outer_e0():
    return simulate(paper_config(rotor__eccentricity=0.0, **OUTER), 4.3)


@pytest.fixture(scope="module")
def healthy_e0():
    return simulate(paper_config(rotor__eccentricity=0.0, fault__type="none"), 4.3)


def test_outer_race_impacts_at_bpfo(outer_e0):
    session, data = outer_e0
    f = session.ground_truth().frequencies
    spec = spectrum(data)
    assert analysis.line_frequency(spec, f.bpfo) == pytest.approx(f.bpfo, abs=0.5)
    assert analysis.line_snr(spec, f.bpfo) >= 20
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    assert analysis.autocorrelation_period(env, FS) == pytest.approx(1 / f.bpfo, rel=5e-3)


def test_outer_race_without_unbalance_has_no_shaft_modulation(outer_e0):
    session, data = outer_e0
    f = session.ground_truth().frequencies
    spec = spectrum(data)
    line = amp(spec, f.bpfo)
    for other in (f.shaft, f.bpfo - f.shaft, f.bpfo + f.shaft):
        assert 20 * np.log10(amp(spec, other) / line) < -40, other
    # Control: the same defect with the paper's unbalance does show the sidebands.
    s2, d2 = simulate(paper_config(**OUTER), 4.3)
    spec2 = spectrum(d2)
    assert analysis.line_snr(spec2, f.bpfo - f.shaft, tol=0.5) >= 20
    assert analysis.line_snr(spec2, f.bpfo + f.shaft, tol=0.5) >= 20


def test_outer_race_bpfo_line_20_db_above_healthy(outer_e0, healthy_e0):
    session, faulty = outer_e0
    _, healthy = healthy_e0
    f = session.ground_truth().frequencies
    assert 20 * np.log10(amp(spectrum(faulty), f.bpfo) / amp(spectrum(healthy), f.bpfo)) >= 20


@pytest.fixture(scope="module")
def ball_run():
    return simulate(load_config(ROOT / "config" / "ball_jis6306.yaml"), 4.3)


def test_ball_defect_line_at_two_bsf_with_ftf_sidebands(ball_run, healthy_e0):
    session, data = ball_run
    f = session.ground_truth().frequencies
    spec = spectrum(data)
    assert analysis.line_frequency(spec, f.two_bsf) == pytest.approx(f.two_bsf, abs=0.5)
    assert analysis.line_snr(spec, f.two_bsf) >= 20
    for side in (f.two_bsf - f.ftf, f.two_bsf + f.ftf):
        assert analysis.line_frequency(spec, side) == pytest.approx(side, abs=0.5)
        assert analysis.line_snr(spec, side) >= 20
    _, healthy = healthy_e0
    assert 20 * np.log10(amp(spec, f.two_bsf) / amp(spectrum(healthy), f.two_bsf)) >= 20


def test_ball_defect_amplitude_modulated_at_ftf(ball_run):
    session, data = ball_run
    f = session.ground_truth().frequencies
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    mod = analysis.impact_modulation(env, FS, 1 / f.two_bsf, fmin=5.0)
    assert mod.frequency == pytest.approx(f.ftf, abs=1.0)
    assert mod.depth >= 0.8


def test_two_defects_on_two_bearings():
    cfg = load_config(ROOT / "config" / "combined_jis6306.yaml")
    session, data = simulate(cfg, 2.3)
    f = session.ground_truth().frequencies
    assert [x.defect.kind for x in session.faults] == ["inner", "outer"]
    right, left = spectrum(data, "right/accel"), spectrum(data, "left/accel")
    assert analysis.line_snr(right, f.bpfi) >= 20
    assert analysis.line_snr(left, f.bpfo) >= 20
    assert amp(left, f.bpfi) < 0.1 * amp(right, f.bpfi)     # each fault on its own bearing


def test_two_defects_on_one_bearing_add_their_lines():
    session, data = simulate(paper_config(fault__angle_mode="geometric", fault__additional=(
        "outer right 5e-4 angle=4.71238898",)), 2.3)
    f = session.ground_truth().frequencies
    spec = spectrum(data)
    assert analysis.line_snr(spec, f.bpfi) >= 20 and analysis.line_snr(spec, f.bpfo) >= 20


@pytest.mark.parametrize("entry,message", [
    ("outer", "expected 'KIND BEARING DIAMETER"),
    ("outer middle 1e-3", "fault.bearing = 'middle'"),
    ("outer left wide", "could not convert"),
    ("ball left 1e-3 colour=red", "unknown option 'colour=red'"),
    ("spall left 1e-3", "fault.type = 'spall'"),
])
def test_bad_additional_defects_are_named(entry, message):
    from bearing_sim_ros.rig.config import ConfigError
    with pytest.raises(ConfigError, match=message):
        paper_config(fault__additional=(entry,))


def test_ready_made_configs_carry_their_signature():
    for name, line in (("paper_jis6306", "bpfi"), ("outer_jis6306", "bpfo"),
                       ("ball_jis6306", "two_bsf"), ("cwru_6205_de_12k", "bpfi"),
                       ("cwru_6205_de_48k", "bpfi")):
        cfg = load_config(ROOT / "config" / f"{name}.yaml")
        session, data = simulate(cfg, 4.3)
        f = session.ground_truth().frequencies.as_dict()
        # 12 kHz leaves little above 1 kHz (the band's top edge is kept below Nyquist).
        band = (500.0, 20000.0) if cfg.sampling.rate < 20000 else analysis.DEFAULT_BAND
        spec = analysis.envelope_spectrum(data["right/accel"][:, 1], cfg.sampling.rate,
                                          band=band)
        assert analysis.line_snr(spec, f[line]) >= 20, name


def test_cwru_kinematics_match_the_published_ratios():
    from bearing_sim_ros.physics.kinematics import frequency_ratios
    b = load_config(ROOT / "config" / "cwru_6205_de_48k.yaml").bearing
    r = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count, b.contact_angle)
    assert (round(r.bpfi, 4), round(r.bpfo, 4), round(r.two_bsf, 4)) == (5.4152, 3.5848, 4.7135)
    assert r.ftf == pytest.approx(0.39828, abs=5e-5)
