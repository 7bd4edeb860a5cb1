"""Defect windows against the bearing's geometry and kinematics, for every kind.

The kernel's table is checked against theory it does not share code with: the
chord a window spans on its race, the pass rates of kinematics.py (BPFI, BPFO,
2 BSF) with a non-zero contact angle, the phase each row starts from, and the
impacts of a defect on a ball other than ball 0, at a start angle other than 0.
"""

import math

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.physics.defects import (Defect, DefectTable, build_table,
                                              load_zone_fraction, parse_defect,
                                              window_angle)
from bearing_sim_ros.physics.kinematics import characteristic_frequencies
from bearing_sim_ros.physics.params import BearingParams, ParameterError
from bearing_sim_ros.rig.session import Session

from conftest import FS, ROOT, SETTLE, simulate

ALPHA = 0.3                                  # rad: a contact angle that changes every race
B = BearingParams(contact_angle=ALPHA)
D, d = B.pitch_diameter, B.ball_diameter
L = 5e-4                                     # defect diameter (m)


def race_diameter(kind):
    """Diameter (m) of the surface the defect sits on, where the ball touches it."""
    return {"inner": D - d * math.cos(ALPHA), "outer": D + d * math.cos(ALPHA), "ball": d}[kind]


@pytest.mark.parametrize("kind", ["inner", "outer", "ball"])
def test_a_geometric_window_spans_a_chord_as_long_as_the_defect(kind):
    beta = window_angle(kind, L, "geometric", D, d, ALPHA, B.inner_race_diameter)
    # A chord subtending beta on a circle of radius R is 2 R sin(beta / 2) long.
    assert race_diameter(kind) * math.sin(beta / 2) == pytest.approx(L, rel=1e-12)


@pytest.mark.parametrize("kind", ["inner", "outer", "ball"])
def test_a_paper_window_is_the_papers_literal_angle(kind):
    beta = window_angle(kind, L, "paper", D, d, ALPHA, B.inner_race_diameter)
    if kind == "inner":
        # The paper: beta = arcsin(l / D_i), with its own inner-race diameter.
        assert B.inner_race_diameter * math.sin(beta) == pytest.approx(L, rel=1e-12)
    else:
        # The same half-chord over doubled diameter: sin(beta) = (l / 2) / (race / 2) / 2.
        assert 2 * race_diameter(kind) * math.sin(beta) == pytest.approx(L, rel=1e-12)
    geometric = window_angle(kind, L, "geometric", D, d, ALPHA, B.inner_race_diameter)
    assert beta < geometric


@pytest.mark.parametrize("kind,line,per_ball", [("inner", "bpfi", True),
                                                ("outer", "bpfo", True),
                                                ("ball", "two_bsf", False)])
def test_windows_pass_at_the_kinematic_defect_frequencies(kind, line, per_ball):
    """Pass rate of a row = |A w + B w_c| / P, times N_b for a race defect, at alpha = 0.3."""
    w = 300.0
    f = characteristic_frequencies(w, D, d, B.ball_count, ALPHA)
    t = build_table([Defect(kind, "right", L, 1e-3)], B)
    wc = 2 * math.pi * f.ftf
    passes = abs(t.coef_shaft[0] * w + t.coef_cage[0] * wc) / t.period[0]
    if per_ball:
        passes *= B.ball_count
    assert passes == pytest.approx(getattr(f, line), rel=1e-12)


@pytest.mark.parametrize("kind,period,g", [("inner", 2 * math.pi, 1.0),
                                           ("outer", 2 * math.pi, 1.0),
                                           ("ball", math.pi, 0.0)])
def test_each_row_starts_at_minus_its_start_angle_and_spreads_over_the_balls(kind, period, g):
    """rho_i(0) = -phi_d0 + G 2 pi i / N_b: a race defect meets the balls in turn, a
    ball defect only its own ball; on the bearing asked for, and on every ball or one."""
    for angle in (0.0, 1.0, 2.5):
        for bearing in ("left", "right"):
            t = build_table([Defect(kind, bearing, L, 1e-3, start_angle=angle, ball_index=3)], B)
            assert t.phases_at(np.zeros(4))[0] == pytest.approx(np.mod(-angle, period),
                                                                abs=1e-12)
            assert t.offset[0] == -angle and t.period[0] == period
            assert t.coef_ball[0] == g
            assert t.bearing[0] == ("left", "right").index(bearing)
            assert t.ball[0] == (3 if kind == "ball" else -1)


def test_a_phase_just_below_zero_wraps_into_the_period():
    # rho = -1e-20 rad: the float remainder is P itself, which is the same place as 0.
    t = DefectTable(*(np.array([v]) for v in (1, -1, 0.0, 1.0, -1e-20, 1.0, 2 * np.pi,
                                              0.1, 1e-6)))
    phase = t.phases_at([0.0, 0.0, 0.0, 0.0])[0]
    assert 0.0 <= phase < 2 * np.pi
    assert min(phase, 2 * np.pi - phase) < 1e-15


def test_limits_of_the_defect_size_and_the_ball_index():
    with pytest.raises(ParameterError, match="must be < bearing.ball_diameter"):
        build_table([Defect("outer", "right", d, 1e-3)], B)          # exactly the ball
    build_table([Defect("outer", "right", 0.999 * d, 1e-3)], B)
    with pytest.raises(ParameterError, match="fault.ball_index = 8: must be < bearing.ball_count"):
        build_table([Defect("ball", "right", L, 1e-3, ball_index=8)], B)
    build_table([Defect("ball", "right", L, 1e-3, ball_index=7)], B)
    # The ball index means nothing to a race defect, so it is not checked there.
    build_table([Defect("inner", "right", L, 1e-3, ball_index=8)], B)


@pytest.mark.parametrize("name,value", [("diameter", 0.0), ("depth", 0.0), ("depth", -0.5),
                                        ("diameter", math.inf), ("depth", math.nan)])
def test_non_physical_sizes_are_refused(name, value):
    kw = {"diameter": L, "depth": 1e-3, name: value}
    with pytest.raises(ParameterError, match=f"fault.{name} = {value!r}: must be > 0 m"):
        Defect("inner", "right", **kw)


def test_the_ground_truth_defect_is_a_value_no_consumer_can_change():
    session = Session(load_config(ROOT / "config" / "ball_jis6306.yaml"))
    truth = session.ground_truth().faults[0].defect
    assert truth == Defect("ball", "right", L, 1e-3) and hash(truth) == hash(
        Defect("ball", "right", L, 1e-3))
    assert Defect("inner", "right", L, 1e-3).start_angle == 0.0   # the default angle
    with pytest.raises(AttributeError):
        truth.diameter = 1e-4
    assert session.ground_truth().faults[0].defect.diameter == L


def test_additional_entries_default_outer_to_the_bottom_of_the_race():
    assert parse_defect("outer left 1e-3").start_angle == 3 * math.pi / 2
    assert parse_defect("inner left 1e-3").start_angle == 0.0
    assert parse_defect("ball left 1e-3").start_angle == 0.0
    assert parse_defect("outer left 1e-3 angle=0.5").start_angle == 0.5
    with pytest.raises(ParameterError, match="expected 'KIND BEARING DIAMETER"):
        parse_defect("inner left")


def brute_force_share(defect, x, y, clearance, n=200_000):
    """Share of the angles a ball of the defect visits where it is compressed."""
    if defect.kind == "outer":
        theta = np.array([defect.start_angle])
    else:
        theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return float(np.mean(x * np.cos(theta) + y * np.sin(theta) > clearance))


@pytest.mark.parametrize("x,y", [(0.0, -1e-5), (7e-6, -4e-6), (-3e-6, 9e-6), (2e-6, 1e-6)])
@pytest.mark.parametrize("kind,angle", [("inner", 0.0), ("ball", 1.0), ("outer", 0.0),
                                        ("outer", 1.2), ("outer", 3 * math.pi / 2),
                                        ("outer", 2.2)])
def test_load_zone_share_matches_the_angles_where_a_ball_is_compressed(x, y, kind, angle):
    df = Defect(kind, "right", L, 1e-3, start_angle=angle)
    clearance = 5e-6
    share = load_zone_fraction(df, x, y, clearance)
    assert share == pytest.approx(brute_force_share(df, x, y, clearance), abs=1e-4)


# -- the mechanism: a ball defect on ball 3, at spin angle 1 rad ----------------------------

def test_a_defect_on_ball_3_strikes_when_theory_opens_its_window_and_ball_3_is_loaded():
    """Impacts where the spin phase 2 pi BSF t - phi_d0 (mod pi) is in [0, beta], and
    only while ball 3 (cage angle w_c t + 2 pi 3 / N_b) is in the load zone at 6 o'clock."""
    angle, ball = 1.0, 3
    cfg = load_config(ROOT / "config" / "ball_jis6306.yaml",
                      {"sensor.noise_stddev": 0.0, "fault.ball_index": ball,
                       "fault.start_angle": angle})
    session, data = simulate(cfg, SETTLE + 1.2)
    bearing = cfg.bearing
    f = characteristic_frequencies(cfg.speed.initial, bearing.pitch_diameter,
                                   bearing.ball_diameter, bearing.ball_count,
                                   bearing.contact_angle)
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    peaks, _ = signal.find_peaks(env, height=0.3 * env.max(),
                                 distance=int(0.5 * FS / f.two_bsf))
    t = data["t"][peaks]
    assert t.size >= 0.9 * 1.2 * f.ftf                 # once per cage turn at least
    beta = 2 * math.asin(cfg.fault.diameter / bearing.ball_diameter)
    m = np.mod(2 * math.pi * f.bsf * t - angle, math.pi)
    dist = np.where(m <= beta, 0.0, np.minimum(m - beta, math.pi - m))
    allowed = 0.02 * math.pi                           # 2 % of an impact period
    assert np.max(dist) <= allowed, np.max(dist) / allowed
    theta = 2 * math.pi * f.ftf * t + 2 * math.pi * ball / bearing.ball_count
    # Within 60 degrees of the bottom, where gravity loads the balls.
    assert np.min(np.cos(theta - 3 * math.pi / 2)) > 0.5, np.min(np.cos(theta - 3 * math.pi / 2))
