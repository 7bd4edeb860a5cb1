"""Intermittent ball contact by its mechanism: impacts come and go as the model says."""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics import kernel
from bearing_sim_ros.physics.intermittency import (BallContact, drop_share, on_track_share,
                                                   track_half_angle)
from bearing_sim_ros.rig.session import Session

from conftest import ROOT
from bearing_sim_ros.rig.config import load_config

CWRU = ROOT / "config" / "cwru_6205_de_12k.yaml"
BALL = {"fault.type": "ball", "fault.diameter": 3.556e-4, "bearing.slip_stddev": 0.0,
        "path.enabled": True}


def drops(overrides, seconds):
    """The defect ball's drop (m) at every simulated sample, and the session."""
    session = Session(load_config(CWRU, {**BALL, **overrides}))
    rows = []
    real = kernel.advance

    def spy(*args):
        steps = real(*args)
        balls, hits = args[-3], args[-2]               # rows written where hits is 1
        rows.append(np.where(hits == 1, balls[:, kernel.BALL_ROWS["drop_rolling_right"], 0],
                             0.0))
        return steps

    kernel.advance = spy                                # the module Session steps with
    try:
        for _ in session.run(seconds):
            pass
    finally:
        kernel.advance = real
    return np.concatenate(rows), session


def passages(u):
    """(start, end) sample ranges where ``u`` > 0."""
    on = np.concatenate([[False], u > 0, [False]])
    edges = np.flatnonzero(np.diff(on.astype(int)))
    return list(zip(edges[::2], edges[1::2]))


def test_the_share_of_passages_with_an_impact_is_the_models():
    """Over some 2800 passages (2 BSF x 20 s), the spall strikes in the share of them that
    the latitude process spends on the track, and only at the frozen spall's window times:
    the kinematics are untouched, whole passages come and go."""
    seconds = 20.0
    frozen, _ = drops({}, seconds)
    wander = {"fault.ball_axis_wander": 0.1, "fault.ball_track_offset": 0.08,
              "fault.ball_axis_correlation_time": 0.005}
    wandering, session = drops(wander, seconds)
    windows = passages(frozen)
    assert len(windows) > 2500
    struck = [bool(np.any(wandering[a:b] > 0)) for a, b in windows]
    # Every drop of the wandering spall lies inside a passage of the frozen one, and is
    # at most the full drop.
    inside = np.zeros(frozen.size, bool)
    for a, b in windows:
        inside[a:b] = True
    assert not np.any(wandering[~inside] > 0)
    assert np.all(wandering <= frozen + 1e-18)
    h = track_half_angle(5e-4, 3.556e-4, 7.94e-3)
    share = on_track_share(h, 0.08, 0.1)
    # Passages 7 ms apart, correlation time 5 ms: about one independent draw per passage.
    sigma = math.sqrt(share * (1 - share) / len(windows)) * 2
    assert np.mean(struck) == pytest.approx(share, abs=4 * sigma)
    assert session._contact.shares()[0] == pytest.approx(share)


def test_a_frozen_spall_is_todays_ball_defect():
    base = load_config(CWRU, {"fault.type": "ball"})
    a = Session(base).advance()
    b = Session(base.with_overrides({"fault.ball_axis_wander": 0.0,
                                     "fault.ball_track_offset": 0.0})).advance()
    assert all(np.array_equal(a[k], b[k]) for k in a.channels)


def test_the_latitude_is_the_documented_gauss_markov_process():
    fs = 48000.0
    contact = BallContact([("a", 5e-4, 3e-4)], 5e-4, 7.94e-3, 0.05, 0.1, 0.002, fs,
                          np.random.default_rng(11))
    lat = np.concatenate([contact.latitudes(4800) for _ in range(200)])[:, 0]
    assert np.mean(lat) == pytest.approx(0.05, abs=0.01)
    assert np.std(lat) == pytest.approx(0.1, rel=0.05)
    phi = math.exp(-1 / (fs * 0.002))
    lag = 96                                            # 2 ms: e^-1
    assert np.corrcoef(lat[:-lag], lat[lag:])[0, 1] == pytest.approx(phi ** lag, abs=0.03)


def test_the_drop_follows_the_chord_the_contact_crosses():
    d, l, h, width = 7.94e-3, 5.334e-4, 2.794e-4, 5e-4
    lam_w = track_half_angle(width, l, d)
    lat = np.array([0.0, math.asin(0.5 * width / (0.5 * d)), 0.5 * (lam_w + 0.063),
                    lam_w - 1e-4, lam_w + 1e-6])
    share = drop_share(lat, width, l, h, d)
    assert share[0] == share[1] == 1.0                  # the centre within the band
    assert 0.0 < share[2] < 1.0 and share[4] == 0.0     # part of it, then off the track
    assert share[3] == pytest.approx(1 / 8)             # the last sliver still strikes


def test_the_process_carries_on_across_calls_and_depths_follow_the_latitudes():
    """Latitudes drawn in pieces are those drawn at once, to rounding (the state ends where
    the last call did), and each row's depth is drop_share of its own latitude and size."""
    fs = 48000.0
    rows = [("a", 5e-4, 3e-4), ("b", 9e-4, 2e-4)]

    def contact(seed):
        return BallContact(rows, 5e-4, 7.94e-3, 0.02, 0.1, 0.002, fs,
                           np.random.default_rng(seed))
    whole = contact(3).latitudes(1000)
    piece = contact(3)
    parts = np.vstack([piece.latitudes(1), piece.latitudes(299), piece.latitudes(700)])
    # To rounding: the state is kept as the latitude, the filter runs on its deviation.
    assert np.allclose(whole, parts, rtol=0, atol=1e-13)
    lat, dep = contact(5).latitudes(2000), contact(5).depths(2000)
    for k, (_, l, h) in enumerate(rows):
        assert np.array_equal(dep[:, k], drop_share(lat[:, k], 5e-4, l, h, 7.94e-3))
    assert 0 < np.mean(dep == 0) < 1 and 0 < np.mean(dep == 1) < 1   # on and off the track


def test_the_share_and_the_band_at_their_edges():
    assert on_track_share(0.1, 0.1, 0.0) == 1.0          # a frozen spall on the edge strikes
    assert on_track_share(0.1, -0.1, 0.0) == 1.0
    assert on_track_share(0.1, 0.1 + 1e-12, 0.0) == 0.0
    # A spall as wide as the ball: the band reaches the poles, whatever the track.
    assert track_half_angle(2e-3, 8e-3, 7.94e-3) == pytest.approx(math.pi / 2)


def test_a_process_starts_from_its_stationary_distribution_and_may_hold_no_rows():
    starts = np.array([BallContact([("a", 5e-4, 3e-4)], 5e-4, 7.94e-3, 0.05, 0.1, 0.002,
                                   48000.0, np.random.default_rng(seed)).latitude[0]
                       for seed in range(600)])
    assert np.mean(starts) == pytest.approx(0.05, abs=0.012)
    assert np.std(starts) == pytest.approx(0.1, rel=0.1)
    assert np.max(np.abs(starts - 0.05)) < 0.5           # Gaussian tails, nothing wild
    empty = BallContact([], 5e-4, 7.94e-3, 0.0, 0.1, 0.002, 48000.0, np.random.default_rng(1))
    assert empty.latitudes(5).shape == (5, 0) and empty.depths(5).shape == (5, 0)
