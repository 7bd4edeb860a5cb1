"""Impacts at the exact event times theory gives, for every defect row.

A spectral line can pass its threshold while the impacts behind it slip now
and then (the ball-defect bug did: its window phase jumped at every shaft and
cage wrap). So these tests look at the mechanism: over more than 40 shaft
revolutions every strong impact of the noise-free presets must lie within 2 %
of a period of one exact comb at the defect frequency, and inside (within the
same 2 %) a window that theory opens at an exactly known time. The lines are
checked as well, on the 1.2 s of data the user recipe takes.
"""

import math

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.physics import kernel
from bearing_sim_ros.rig.session import Session

from conftest import FS, ROOT, SETTLE, paper_config, simulate

ANALYSED = 1.2     # s after the settling time
TOLERANCE = 0.02   # of one impact period

CASES = {
    # name: (config, comb frequency, how often the defect passes the load zone,
    #        lines that must stand >= 20 dB above the floor)
    "ball": (lambda: load_config(ROOT / "config" / "ball_jis6306.yaml",
                                 {"sensor.noise_stddev": 0.0}),
             "two_bsf", "ftf", lambda f: [f.two_bsf, f.two_bsf - f.ftf, f.two_bsf + f.ftf]),
    "outer": (lambda: load_config(ROOT / "config" / "outer_jis6306.yaml",
                                  {"sensor.noise_stddev": 0.0}),
              "bpfo", "bpfo", lambda f: [f.bpfo, 2 * f.bpfo]),
    "inner": (paper_config, "bpfi", "shaft",
              lambda f: [f.bpfi, f.bpfi - f.shaft, f.bpfi + f.shaft]),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    make, line, loaded, lines = CASES[request.param]
    session, data = simulate(make(), SETTLE + ANALYSED)
    return request.param, session, data, line, loaded, lines


def strong_impacts(data, f_comb):
    """Times (s) of the envelope peaks of right/accel y above 30 % of the largest."""
    env = analysis.envelope(data["right/accel"][:, 1], FS)
    peaks, _ = signal.find_peaks(env, height=0.3 * env.max(), distance=int(0.5 * FS / f_comb))
    return data["t"][peaks]


def window_distance(session, t):
    """Distance (rad of window phase) of each time in ``t`` from the nearest open window.

    From theory alone: at constant speed the row's phase is ``rho(0) + rate t``
    with rate = A w + B w_c, for each ball its own offset G 2 pi i / N_b, and
    the window is open while rho mod P lies in [0, beta].
    """
    table = session.model.table([f.defect for f in session.faults])
    assert len(table) == 1
    rho0 = table.phases_at(np.zeros(4))[0]
    w = session.config.speed.initial
    rate = table.coef_shaft[0] * w + table.coef_cage[0] * w * session._cage_ratio
    period, beta = table.period[0], table.width[0]
    nb = session.model.ball_count
    balls = [table.ball[0]] if table.ball[0] >= 0 else range(nb)
    best = np.full(t.size, np.inf)
    for i in balls:
        m = np.mod(rho0 + rate * t + table.coef_ball[0] * 2 * math.pi * i / nb, period)
        # 0 inside [0, beta]; else the shorter way round to either edge.
        dist = np.where(m <= beta, 0.0, np.minimum(m - beta, period - m))
        best = np.minimum(best, dist)
    return best, abs(rate)


def test_every_strong_impact_on_one_exact_comb(case):
    name, session, data, line, loaded, _ = case
    f = session.ground_truth().frequencies
    f_comb = getattr(f, line)
    assert ANALYSED * f.shaft >= 40
    t = strong_impacts(data, f_comb)
    # An inner or ball defect strikes hard only while it passes the load zone,
    # once a shaft or cage turn; a fixed outer defect at 6 o'clock on every pass.
    assert t.size >= 0.9 * ANALYSED * getattr(f, loaded), (name, t.size)
    phase = np.mod(t * f_comb, 1.0)
    ref = np.angle(np.mean(np.exp(2j * np.pi * phase))) / (2 * np.pi)
    residual = np.mod(phase - ref + 0.5, 1.0) - 0.5
    assert np.max(np.abs(residual)) < TOLERANCE, (name, np.round(residual[np.abs(residual)
                                                                          >= TOLERANCE], 3))


def test_every_strong_impact_inside_a_theoretical_window(case):
    name, session, data, line, _, _ = case
    f_comb = getattr(session.ground_truth().frequencies, line)
    t = strong_impacts(data, f_comb)
    dist, rate = window_distance(session, t)
    # 2 % of an impact period, in window-phase radians.
    allowed = TOLERANCE * rate / f_comb
    assert np.max(dist) <= allowed, (name, np.max(dist) / allowed)


def test_lines_stand_20_db_above_the_floor(case):
    name, session, data, _, _, lines = case
    spec = analysis.envelope_spectrum(data["right/accel"][:, 1], FS)
    for f0 in lines(session.ground_truth().frequencies):
        assert analysis.line_frequency(spec, f0) == pytest.approx(f0, abs=0.5), (name, f0)
        assert analysis.line_snr(spec, f0) >= 20, (name, f0, analysis.line_snr(spec, f0))


# -- the kernel's window phases ---------------------------------------------------------

def test_window_phases_are_continuous_across_shaft_and_cage_wraps():
    """Each row's phase equals A Phi + B Phi_c + C of the unwrapped angles, sample after sample.

    Ball, inner and outer rows together, over 60 shaft and 23 cage revolutions,
    checked every 7 samples (so block edges fall everywhere) against the exact
    constant-speed phase ``rho(0) + (A w + B w_c) t``.
    """
    cfg = load_config(ROOT / "config" / "ball_jis6306.yaml", {
        "sensor.noise_stddev": 0.0,
        "fault.additional": ["inner left 3e-4", "outer left 3e-4 angle=4.712",
                             "ball left 3e-4 ball=3 angle=1.0"]})
    session = Session(cfg)
    table = session._table
    assert len(table) == 4
    w = cfg.speed.initial
    wc = w * session._cage_ratio
    rate = table.coef_shaft * w + table.coef_cage * wc
    rho0 = session._phase.copy()
    assert np.allclose(rho0, np.mod(table.offset, table.period))
    n, step = 0, 7
    worst = 0.0
    while session.angles[2] < 60:
        session.advance(step)
        n += step
        t = n / FS
        expected = np.mod(rho0 + rate * t, table.period)
        diff = np.mod(session._phase - expected + table.period / 2, table.period) - table.period / 2
        worst = max(worst, float(np.max(np.abs(diff))))
        assert np.all((session._phase >= 0) & (session._phase < table.period))
    assert session.angles[3] >= 23          # the cage wrapped many times too
    assert worst < 1e-9, worst
    # The non-integer spin factor is what made the ball rows fragile.
    spin = table.coef_shaft[table.period < math.pi + 1e-12]
    assert np.all(np.abs(spin - np.round(spin)) > 0.1)


def test_window_phase_of_a_new_defect_follows_the_unwrapped_angles():
    """A fault set mid-run starts at the phase theory gives for that instant.

    The spin phase of a ball defect set after many revolutions is the one the
    same defect has had since t = 0 in a run that carried it all along.
    """
    base = load_config(ROOT / "config" / "ball_jis6306.yaml", {"sensor.noise_stddev": 0.0})
    carried = Session(base)
    late = Session(base.with_overrides({"fault.type": "none"}))
    for _ in range(37):
        carried.advance()
        late.advance()
    late.set_fault(base.fault)
    assert late._phase == pytest.approx(carried._phase, abs=1e-9)
    assert late.angles[2] > 10 and late.angles[3] > 4


def test_kernel_advances_each_phase_by_its_own_rate():
    """The compiled kernel, called directly: phases wrap to [0, P) and move at A w + B w_c."""
    cfg = load_config(ROOT / "config" / "ball_jis6306.yaml")
    session = Session(cfg)
    t = session._table
    n = 48000
    w = np.full(n, 300.0)
    wc = w * session._cage_ratio
    angles = kernel.fresh_angles()
    phase = t.phases_at(angles)
    start = phase.copy()
    kernel.advance(session.state.copy(), angles, phase, float(FS), w, np.zeros(n), wc,
                   np.zeros(n), session.model.params, session.model.ball_count,
                   session.model.ball_cos, session.model.ball_sin, *t.columns,
                   cfg.sampling.max_step, np.empty((n, kernel.N_OUT)), session._no_balls,
                   session._no_hits, session._no_depths)
    rate = t.coef_shaft * 300.0 + t.coef_cage * wc[0]
    expected = np.mod(start + rate * n / FS, t.period)
    assert phase == pytest.approx(expected, abs=1e-10)
    assert angles[2] == 47 and angles[3] == 18     # 1 s: 47.7 shaft, 18.4 cage turns
