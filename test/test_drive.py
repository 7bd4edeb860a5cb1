"""Speed set-points: ramp-limited, continuous in speed and phase, validated."""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics.drive import SpeedRamp
from bearing_sim_ros.rig.session import Session, SpeedCommandError, concatenate

from conftest import paper_config


def test_ramp_reaches_target_at_max_acceleration():
    ramp = SpeedRamp(300.0, 100.0, 48000)
    ramp.set_target(350.0, at_sample=0)
    w, acc = ramp.profile(0, 48000)
    assert w[0] == 300.0
    assert np.max(np.abs(acc)) <= 100.0 * (1 + 1e-9)
    reached = np.argmax(w >= 350.0)
    assert reached / 48000 == pytest.approx(0.5, abs=1 / 48000)
    assert np.all(w[reached:] == 350.0)
    assert np.all(np.diff(w) >= 0)


def test_speed_and_phase_continuous_through_changes():
    cfg = paper_config(speed__max_acceleration=500.0)
    session = Session(cfg)
    blocks = [session.advance() for _ in range(10)]
    session.set_speed(200.0)
    blocks += [session.advance() for _ in range(20)]
    session.set_speed(260.0)              # reversed mid-ramp
    blocks += [session.advance() for _ in range(30)]
    data = concatenate(blocks)
    w, phi, t = data["shaft/speed"], data["shaft/angle"], data["t"]
    assert np.max(np.abs(np.diff(w))) * cfg.sampling.rate <= 500.0 * (1 + 1e-9)
    # The angle is the integral of speed: trapezoids of a piecewise-linear speed are exact.
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    assert np.max(np.abs(phi - phi[0] - integral)) < 1e-9
    assert w[-1] == pytest.approx(260.0)
    assert session.ground_truth().frequencies.shaft == pytest.approx(260.0 / (2 * math.pi))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0, 1000.5, "fast"])
def test_bad_speed_commands_refused_and_state_kept(bad):
    session = Session(paper_config())
    session.advance()
    with pytest.raises(SpeedCommandError) as err:
        session.set_speed(bad)
    assert "rad/s" in str(err.value) and "1000" in str(err.value)
    assert session.ramp.target == 300.0
    assert session.advance()["shaft/speed"][0] == 300.0


def test_unbalance_follows_the_angle_during_a_ramp():
    """At e > 0 the disk orbit turns with the shaft even while accelerating."""
    cfg = paper_config(fault__type="none", speed__max_acceleration=2000.0,
                       speed__initial=100.0)
    session = Session(cfg)
    session.set_speed(400.0)
    data = concatenate(session.run(0.6))
    assert data["shaft/speed"][-1] == 400.0
    x = data["disk/displacement"][:, 0]
    late = data["t"] > 0.35
    spec = np.abs(np.fft.rfft((x[late] - x[late].mean()) * np.hanning(late.sum())))
    freqs = np.fft.rfftfreq(late.sum(), 1 / cfg.sampling.rate)
    assert freqs[np.argmax(spec)] == pytest.approx(400 / (2 * np.pi), abs=4)


@pytest.mark.parametrize("start,target", [(100.0, 150.0), (150.0, 100.0)])
def test_time_to_target_counts_down_at_the_ramp_rate(start, target):
    ramp = SpeedRamp(initial=start, max_acceleration=100.0, sample_rate=1000)
    ramp.set_target(target, at_sample=0)
    assert ramp.time_to_target(0) == pytest.approx(0.5, rel=1e-12)
    assert ramp.time_to_target(200) == pytest.approx(0.3, rel=1e-12)
    assert ramp.time_to_target(800) == 0.0
    assert ramp.speed_at(200) == pytest.approx(start + math.copysign(20.0, target - start))


def test_speeds_before_a_set_point_are_the_speed_it_started_from():
    ramp = SpeedRamp(initial=100.0, max_acceleration=1000.0, sample_rate=1000)
    ramp.set_target(110.0, at_sample=50)
    w, acc = ramp.profile(40, 20)
    assert w[:11].tolist() == [100.0] * 11          # samples 40..50: not ramping yet
    assert w[11:].tolist() == pytest.approx([100.0 + k for k in range(1, 10)])
    assert acc[:10].tolist() == [0.0] * 10 and acc[10] == pytest.approx(1000.0)


@pytest.mark.parametrize("speed", [0.0, 1e-9, 188.18, 300.0, 1e4])
def test_a_steady_speed_s_profile_is_what_the_general_path_gives(speed):
    """profile() returns a steady speed without evaluating the ramp; its numbers are the
    general path's to the bit (speeds, and accelerations of +0.0), from any sample on."""
    ramp = SpeedRamp(initial=speed, max_acceleration=250.0, sample_rate=48000)
    for start in (0, 1, 960, 10 ** 9 + 7):
        for n in (1, 7, 960):
            w, acc = ramp.profile(start, n)
            general = ramp._speeds(np.arange(start, start + n + 1))
            assert w.tobytes() == general[:-1].tobytes()
            assert acc.tobytes() == (np.diff(general) * ramp.sample_rate).tobytes()
            assert w.dtype == acc.dtype == np.float64 and w.flags.writeable
    ramp.set_target(speed + 1.0, at_sample=5)            # a ramp again: the general path
    w, acc = ramp.profile(0, 20)
    assert w[:6].tolist() == [speed] * 6 and acc[5] == pytest.approx(250.0) and w[6] > speed
