"""Session API: blocks, runtime faults, determinism, integrator health."""

import numpy as np
import pytest

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.physics.params import FaultParams, ParameterError
from bearing_sim_ros.rig.session import IntegratorError, Session, concatenate

from conftest import FS, paper_config


def test_block_shapes_and_contiguity():
    session = Session(paper_config())
    a, b = session.advance(), session.advance(100)
    assert a.n == 960 and b.n == 100
    assert (a.seq, b.seq) == (0, 1)
    assert b.t0 == pytest.approx(a.t0 + a.n / FS)
    for name in ("left/accel", "right/accel", "left/velocity", "right/displacement",
                 "disk/displacement", "right/force"):
        assert a[name].shape == (960, 2)
    assert a["shaft/angle"].shape == (960,)


def test_runtime_fault_injection_keeps_state_and_records_onset():
    session = Session(paper_config(fault__type="none"))
    healthy = concatenate([session.advance() for _ in range(60)])
    state = session.state.copy()
    onset = session.time
    session.set_fault(FaultParams(type="inner", bearing="right", diameter=5e-4,
                                  angle_mode="paper", start_angle=0.0))
    assert np.array_equal(session.state, state)       # no reset
    truth = session.ground_truth()
    assert len(truth.faults) == 1 and truth.faults[0].onset == pytest.approx(onset)
    faulty = concatenate([session.advance() for _ in range(100)])
    f = truth.frequencies
    before = analysis.envelope_spectrum(healthy["right/accel"][:, 1][int(0.3 * FS):], FS)
    after = analysis.envelope_spectrum(faulty["right/accel"][:, 1], FS)
    assert analysis.line_snr(after, f.bpfi) >= 20
    assert analysis.line_amplitude(after, f.bpfi) > 10 * analysis.line_amplitude(before, f.bpfi)


def test_bad_fault_change_leaves_the_old_fault():
    session = Session(paper_config())
    before = session.faults
    with pytest.raises(ParameterError, match="fault.diameter"):
        session.set_fault(FaultParams(type="inner", diameter=0.02))
    assert session.faults == before


def test_same_config_and_seed_same_stream_other_seed_differs():
    cfg = paper_config(sensor__noise_stddev=1.0, sensor__seed=42)
    a = Session(cfg).advance(2000)
    b = Session(cfg).advance(2000)
    c = Session(paper_config(sensor__noise_stddev=1.0, sensor__seed=43)).advance(2000)
    assert np.array_equal(a["right/accel"], b["right/accel"])
    assert not np.array_equal(a["right/accel"], c["right/accel"])
    # Noise is on the accelerometer only; the dynamics are untouched.
    assert np.array_equal(a["right/velocity"], c["right/velocity"])
    noise = a["right/accel"] - a["right/accel_true"]
    assert np.std(noise) == pytest.approx(1.0, rel=0.05)


def test_divergence_is_reported_and_state_restored():
    # A linearly stable config (test_stability refuses the unstable ones) that 1 mm of
    # unbalance at 1000 rad/s throws beyond the model's 1 mm range.
    session = Session(paper_config(rotor__eccentricity=1e-3, speed__initial=1000.0))
    with pytest.raises(IntegratorError, match="diverged"):
        for _ in range(50):
            state = session.state.copy()
            session.advance()
    assert np.array_equal(session.state, state)
    assert np.all(np.isfinite(session.state))
