"""model.md, "What a correct implementation shows", inner-ring case at 300 rad/s.

Every figure is computed from signals the model simulates and compared with
theory: kinematic frequencies, the static load, and converged runs.
"""

import numpy as np
import pytest

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.physics.kinematics import frequency_ratios

from conftest import FS, paper_config, simulate

RATIO_BPFI = frequency_ratios(0.052, 0.0119, 8, 0.0).bpfi


def spectrum(data, channel, axis):
    return analysis.envelope_spectrum(data[channel][:, axis], FS)


@pytest.mark.parametrize("channel,axis", [("right/accel", 1), ("right/velocity", 0)],
                         ids=["a_yR", "v_xR"])
def test_fault_line_at_bpfi(paper_run, channel, axis):
    session, data = paper_run
    f = session.ground_truth().frequencies
    spec = spectrum(data, channel, axis)
    assert analysis.line_frequency(spec, f.bpfi) == pytest.approx(f.bpfi, abs=0.5)
    assert analysis.line_snr(spec, f.bpfi) >= 20.0


@pytest.mark.parametrize("sign", [-1, 1], ids=["lower", "upper"])
def test_shaft_rate_sidebands(paper_run, sign):
    session, data = paper_run
    f = session.ground_truth().frequencies
    spec = spectrum(data, "right/accel", 1)
    line = f.bpfi + sign * f.shaft
    assert analysis.line_frequency(spec, line) == pytest.approx(line, abs=0.5)
    assert analysis.line_snr(spec, line) >= 20.0


def test_impact_period_from_autocorrelation(paper_run):
    session, data = paper_run
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    period = analysis.autocorrelation_period(env, FS)
    assert period == pytest.approx(4.261e-3, rel=5e-3)
    assert period == pytest.approx(1.0 / session.ground_truth().frequencies.bpfi, rel=1e-3)


def test_impacts_modulated_at_shaft_rate(paper_run):
    session, data = paper_run
    f = session.ground_truth().frequencies
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    mod = analysis.impact_modulation(env, FS, 1.0 / f.bpfi)
    assert mod.frequency == pytest.approx(f.shaft, abs=1.0)
    assert mod.depth >= 0.8


def test_impacts_continue_every_revolution(paper_run):
    """The paper's literal MOD test stops after one revolution; ours must not."""
    session, data = paper_run
    f = session.ground_truth().frequencies
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    rev = int(FS / f.shaft)
    per_rev = env[: env.size // rev * rev].reshape(-1, rev).max(axis=1)
    assert per_rev.size >= 90
    assert per_rev.min() > 0.5 * np.median(per_rev)


def test_healthy_bpfi_line_is_20_db_lower(paper_run, healthy_run):
    session, faulty = paper_run
    _, healthy = healthy_run
    f = session.ground_truth().frequencies
    a_fault = analysis.line_amplitude(spectrum(faulty, "right/accel", 1), f.bpfi)
    a_healthy = analysis.line_amplitude(spectrum(healthy, "right/accel", 1), f.bpfi)
    assert 20 * np.log10(a_fault / a_healthy) >= 20.0


def test_healthy_bearing_shows_varying_compliance_at_bpfo(healthy_run):
    session, data = healthy_run
    f = session.ground_truth().frequencies
    spec = spectrum(data, "right/accel", 1)
    assert analysis.line_frequency(spec, f.bpfo) == pytest.approx(f.bpfo, abs=0.5)
    assert analysis.line_snr(spec, f.bpfo) >= 20.0


def test_defect_size_raises_response_monotonically():
    rms, pp = [], []
    for diameter in (0.1e-3, 0.3e-3, 0.5e-3, 0.8e-3, 1.1e-3, 1.5e-3):
        _, data = simulate(paper_config(fault__diameter=diameter), 1.3)
        a = data["right/accel"][:, 1]
        force = data["right/force"][:, 1]
        rms.append(np.std(a))
        pp.append(np.ptp(force))
    assert np.all(np.diff(rms) > 0), rms
    assert np.all(np.diff(pp) > 0), pp


@pytest.mark.parametrize("speed", [200.0, 400.0])
def test_bpfi_scales_with_speed(speed):
    session, data = simulate(paper_config(speed__initial=speed), 2.3)
    f = session.ground_truth().frequencies
    assert f.shaft == pytest.approx(speed / (2 * np.pi))
    spec = spectrum(data, "right/accel", 1)
    measured = analysis.line_frequency(spec, f.bpfi, tol=0.02 * f.bpfi)
    assert measured / f.shaft == pytest.approx(RATIO_BPFI, rel=2e-3)
    assert analysis.line_snr(spec, f.bpfi) >= 20.0


def test_halving_the_step_changes_waveforms_below_1e_4():
    cfg = paper_config()
    _, coarse = simulate(cfg, 1.0)
    _, fine = simulate(paper_config(sampling__max_step=cfg.sampling.max_step / 2), 1.0)
    for channel in ("right/accel", "right/velocity", "right/displacement", "right/force",
                    "left/accel", "left/displacement"):
        for axis in (0, 1):
            err = np.sqrt(np.mean((coarse[channel][:, axis] - fine[channel][:, axis]) ** 2))
            assert err / np.std(fine[channel][:, axis]) < 1e-4, (channel, axis)


def test_ten_seconds_stable():
    cfg = paper_config()
    _, data = simulate(cfg, 10.0, settle=0.0)
    for channel in ("right/displacement", "left/displacement", "disk/displacement"):
        assert np.all(np.isfinite(data[channel]))
    for channel in ("right/displacement", "left/displacement"):
        assert np.max(np.abs(data[channel])) < 30e-6
