"""The compiled kernel, instant by instant and sample by sample, against theory.

- The right-hand side against the independent numpy transcription
  (physics/reference.py) at random states, with clearance drops on either
  bearing, and the unbalance under angular acceleration against the second
  derivative of the eccentric mass's own path.
- During a speed ramp, the angles and every window phase follow the exact
  quadratics of the speed integral, and a defect's drops start and end on the
  window edges that the quadratic's roots give.
- Where the compiled code is cached when the package directory is read-only.
"""

import math
import os

import numpy as np
import pytest

from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.physics import kernel
from bearing_sim_ros.physics.reference import ReferenceModel
from bearing_sim_ros.rig.session import Session, concatenate

from conftest import FS, ROOT, paper_config

RNG = np.random.default_rng(20261215)


def model_and_reference(cfg):
    session = Session(cfg)
    ref = ReferenceModel(cfg.rotor, cfg.bearing, cfg.speed.initial)
    return session.model, ref


def random_state(model, scale):
    """A state near the static equilibrium: journals pushed into their balls."""
    y = np.zeros(12)
    y[:6] = model.static_equilibrium(0.0)[:6] + scale * RNG.standard_normal(6)
    y[6:] = 1e-3 * RNG.standard_normal(6)
    return y


@pytest.mark.parametrize("writable,preset,xdg,expected", [
    (False, None, "/x/cache", "/x/cache/bearing_sim_ros/numba"),
    (False, None, None, os.path.join(os.path.expanduser("~"), ".cache", "bearing_sim_ros",
                                     "numba")),
    (False, "/mine", "/x/cache", "/mine"),
    (True, None, "/x/cache", None),
])
def test_compiled_code_is_cached_in_the_users_cache_when_the_package_is_read_only(
        monkeypatch, writable, preset, xdg, expected):
    here = os.path.dirname(os.path.abspath(kernel.__file__))
    monkeypatch.setattr(os, "access", lambda path, mode: writable if path == here else True)
    for name, value in (("NUMBA_CACHE_DIR", preset), ("XDG_CACHE_HOME", xdg)):
        if value is None:
            monkeypatch.delenv(name, raising=False)
        else:
            monkeypatch.setenv(name, value)
    kernel._cache_dir_fallback()
    assert os.environ.get("NUMBA_CACHE_DIR") == expected


@pytest.mark.parametrize("bearing", ["left", "right"])
def test_right_hand_side_equals_the_reference_transcription(bearing):
    # Unequal journals, so no two parameters of the equations are the same number.
    cfg = paper_config(**{"rotor.external_load_x": 0.0, "rotor.external_load_y": 0.0,
                          "rotor.bearing_mass_left": 6.0, "rotor.bearing_mass_right": 3.0,
                          "rotor.disk_damping": 2300.0})
    model, ref = model_and_reference(cfg)
    ref.defect_bearing = bearing
    nb = model.ball_count
    w = cfg.speed.initial
    for _ in range(20):
        y = random_state(model, 2e-6)
        t = RNG.uniform(0, 0.1)
        u = np.where(RNG.random(nb) < 0.4, RNG.uniform(0, 5e-6, nb), 0.0)
        zero = np.zeros(nb)
        dy, force = model.derivative(y, phi=math.fmod(w * t, 2 * math.pi),
                                     phic=math.fmod(ref.wc * t, 2 * math.pi), w=w,
                                     u_left=u if bearing == "left" else zero,
                                     u_right=u if bearing == "right" else zero)
        expected = ref.rhs(t, y, u_override=u)
        scale = np.maximum(np.abs(expected), 1e-9)
        assert np.max(np.abs(dy - expected) / scale) < 1e-9
        # The bearing forces are what the journals' equations are made of:
        # F = m a + c_b v + k (x_journal - x_disk) + m g (y).
        r = model.rotor
        for j, (mass, col) in enumerate(((r.bearing_mass_left, 4), (r.bearing_mass_left, 5),
                                         (r.bearing_mass_right, 0), (r.bearing_mass_right, 1))):
            expected_force = (mass * dy[6 + col] + r.bearing_damping * y[6 + col]
                              + r.shaft_stiffness * (y[col] - y[2 + col % 2])
                              + (mass * r.gravity if col % 2 else 0.0))
            assert force[j] == pytest.approx(expected_force, rel=1e-9, abs=1e-6)


def exact_edge_times(h, r0, rb, ra, period, width):
    """Every tau in (0, h) where r0 + rb tau + ra tau^2 / 2 = edge + m period (numpy roots)."""
    r1 = r0 + h * (rb + 0.5 * ra * h)
    lo, hi = min(r0, r1), max(r0, r1)
    times = []
    for edge in (0.0, width):
        for m in range(math.floor((lo - edge) / period), math.ceil((hi - edge) / period) + 1):
            for tau in np.roots([0.5 * ra, rb, r0 - edge - m * period]):
                if abs(tau.imag) < 1e-30 and 0.0 < tau.real < h:
                    times.append(tau.real)
    return np.sort(times)


def offsets(ball_phase, d_g, period):
    offs = np.empty((len(d_g), len(ball_phase)))
    kernel._offsets(ball_phase, np.asarray(d_g, float), np.asarray(period, float), offs)
    return offs


def test_break_times_are_the_roots_of_the_phase_quadratic():
    """Window edges within one sample, for rows that speed up, slow down or run backwards,
    on every ball or on one, against the roots of each ball's phase quadratic."""
    found = sum(check_breaks(np.random.default_rng(seed)) for seed in range(12))
    assert found >= 30


def check_breaks(rng):
    nb, h = 8, 1.0 / FS
    ball_phase = 2 * math.pi * np.arange(nb) / nb
    rows = 5
    period = rng.choice([math.pi, 2 * math.pi], rows)
    width = rng.uniform(0.01, 0.3, rows) * period
    rate = rng.choice([-1, 1], rows) * rng.uniform(1e4, 6e4, rows)     # rad/s
    # Large curvatures (so the quadratic term moves the roots), but the phase keeps
    # its direction within the sample, as any speed profile does in 1/FS.
    curv = -rate / h * rng.uniform(-0.9, 0.9, rows)
    phase = rng.uniform(0, 1, rows) * period
    d_ball = np.where(rng.random(rows) < 0.5, -1, rng.integers(0, nb, rows)).astype(np.int64)
    d_g = np.where(period < 4, 0.0, 1.0)
    # The kernel reuses one scratch buffer for every sample: stale entries (here later
    # than any break) past the ones found must not leak into the sort.
    out = np.full(kernel.MAX_BREAKS, 1.0)
    budget, inside = unknown(rows, nb)
    n, near = kernel._breaks(h, nb, ball_phase, phase, rate, curv, np.zeros(rows, np.int64),
                             d_ball, d_g, period, width, offsets(ball_phase, d_g, period), out,
                             budget, inside)
    assert near == relevant_not_passed_over(budget, d_ball)
    expected = []
    for k in range(rows):
        for i in range(nb):
            if d_ball[k] >= 0 and d_ball[k] != i:
                continue
            expected.extend(exact_edge_times(h, phase[k] + d_g[k] * ball_phase[i], rate[k],
                                             curv[k], period[k], width[k]))
    expected = np.sort(expected)
    assert n == expected.size
    assert out[:n] == pytest.approx(expected, rel=1e-9, abs=1e-18)
    assert np.all(np.diff(out[:n]) >= 0)
    return n


def relevant_not_passed_over(budget, d_ball, rate=None, curv=None, h=None):
    """Balls a row's defect concerns whose budget says they were not passed over, with a
    row that does not move at all (step 0) counted once: what ``_breaks`` returns second."""
    count = 0
    for k in range(budget.shape[0]):
        if rate is not None and h * (rate[k] + 0.5 * curv[k] * h) == 0.0:
            count += 1
            continue
        balls = range(budget.shape[1]) if d_ball[k] < 0 else [d_ball[k]]
        count += sum(1 for i in balls if budget[k, i] <= 0)
    return count


def unknown(rows, nb):
    """``_breaks``' distance budgets and window sides, as at a block's first sample: none
    known yet, so every ball is reduced afresh."""
    return np.full((rows, nb), -1.0), np.zeros((rows, nb), dtype=np.bool_)


def exact_breaks(h, nb, ball_phase, phase, rate, curv, d_ball, d_g, period, width):
    """The window edges by reducing every ball's own phase, as the kernel did before it
    passed over balls far from an edge: the same floating-point steps, in Python."""
    found = []
    for k in range(len(phase)):
        rb, ra = rate[k], curv[k]
        step = h * (rb + 0.5 * ra * h)
        if step == 0.0:
            continue
        for i in range(nb):
            if d_ball[k] >= 0 and d_ball[k] != i:
                continue
            r0 = phase[k] + d_g[k] * ball_phase[i]
            r1 = r0 + step
            lo, hi = min(r0, r1), max(r0, r1)
            span = hi - lo
            m_lo = lo - period[k] * math.floor(lo / period[k])
            for edge in (0.0, width[k]):
                gap = edge - m_lo
                if gap < 0.0:
                    gap += period[k]
                while gap <= span:
                    tau = kernel._root(r0, r1, rb, ra, lo + gap)
                    if 0.0 < tau < h:
                        found.append(tau)
                    gap += period[k]
    return sorted(found)


def exact_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, d_g, period, width, u):
    """(2, nb) drops at ``tau`` by reducing every ball's own phase exactly (left, right)."""
    want = np.zeros((2, nb))
    for k in range(len(phase)):
        base = phase[k] + tau * (rate[k] + 0.5 * curv[k] * tau)
        for i in range(nb):
            if ball[k] >= 0 and ball[k] != i:
                continue
            rho = base + d_g[k] * ball_phase[i]
            if rho - period[k] * math.floor(rho / period[k]) <= width[k]:
                want[bearing[k], i] = max(want[bearing[k], i], u[k])
    return want


def edge_phases(rng, rows, nb, ball_phase, d_g, period, width, ball):
    """Row phases that put one ball within 1e-16 ... 1e-6 rad of an edge, either side."""
    i = rng.integers(0, nb, rows)
    i = np.where(ball >= 0, ball, i)
    edge = np.where(rng.random(rows) < 0.5, 0.0, width)
    near = rng.choice([-1, 1], rows) * 10.0 ** rng.uniform(-16, -6, rows)
    return np.mod(edge + near - d_g * ball_phase[i], period)


def test_balls_passed_over_near_an_edge_change_nothing():
    """Phases a hair from a window edge, where the shortcut's own phase and the exact
    reduction may round apart: the break times and the drops are the exact ones, bit for
    bit, over thousands of such samples (the shortcut only ever skips work)."""
    rng = np.random.default_rng(21)
    nb, h = 9, 1.0 / FS
    ball_phase = 2 * math.pi * np.arange(nb) / nb
    breaks_seen = in_window = 0
    for _ in range(3000):
        rows = 3
        period = rng.choice([math.pi, 2 * math.pi, 2 * math.pi / 9], rows)
        width = rng.uniform(0.001, 0.3, rows) * period
        d_g = rng.choice([0.0, 1.0, -2.6, 5.1], rows)
        ball = np.where(rng.random(rows) < 0.5, -1, rng.integers(0, nb, rows)).astype(np.int64)
        phase = edge_phases(rng, rows, nb, ball_phase, d_g, period, width, ball)
        # From a standstill (the phase does not move at all) to fast, either way.
        rate = rng.choice([0.0, 1e-3, 1.0, 3e4], rows) * rng.choice([-1, 1], rows)
        curv = rng.choice([0.0, 1e6], rows) * rng.choice([-1, 1], rows)
        offs = offsets(ball_phase, d_g, period)
        out = np.empty(kernel.MAX_BREAKS)
        n, _ = kernel._breaks(h, nb, ball_phase, phase, rate, curv, np.zeros(rows, np.int64),
                              ball, d_g, period, width, offs, out, *unknown(rows, nb))
        want = exact_breaks(h, nb, ball_phase, phase, rate, curv, ball, d_g, period, width)
        assert out[:n].tolist() == want
        breaks_seen += n
        tau = rng.choice([0.0, rng.uniform(0, h)])
        bearing = rng.integers(0, 2, rows).astype(np.int64)
        u = rng.uniform(1e-6, 5e-6, rows)
        u_left, u_right = np.empty(nb), np.empty(nb)
        kernel._set_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, d_g, period,
                          width, u, offs, u_left, u_right, *unknown(rows, nb))
        want = exact_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, d_g, period,
                           width, u)
        assert np.array_equal(u_left, want[0]) and np.array_equal(u_right, want[1])
        in_window += np.count_nonzero(want)
    assert breaks_seen > 1000 and in_window > 1000


def test_distance_budgets_carried_from_sample_to_sample_change_nothing():
    """``_breaks`` carries, per ball, a lower bound of its distance to a window edge from
    one sample to the next, and passes the ball over while the bound exceeds the
    sample's reach; ``_set_drops`` then takes the window side it noted. Over 12,000
    samples of rows whose speed ramps up from standstill, down to it and up again
    (dozens of revolutions, hundreds of window passages per row), with the phases
    advanced and wrapped as ``advance`` does and the bounds reset every
    ``BUDGET_SAMPLES``: every sample's breaks, and the drops at every segment's middle,
    equal the exact reduction of every ball's own phase, bit for bit; and the bounds
    are carried for most balls in most samples (the shortcut is taken)."""
    rng = np.random.default_rng(34)
    nb, h, samples = 9, 1.0 / FS, 12000
    ball_phase = 2 * math.pi * np.arange(nb) / nb
    rows = 3
    period = np.array([2 * math.pi, math.pi, 2 * math.pi / 9])
    width = rng.uniform(0.01, 0.3, rows) * period
    d_g = np.array([1.0, 0.0, -2.6])
    ball = np.array([-1, -1, 4], dtype=np.int64)
    bearing = np.array([0, 1, 0], dtype=np.int64)
    u = rng.uniform(1e-6, 5e-6, rows)
    top = rng.uniform(300.0, 3000.0, rows) * np.array([1, -1, 1])    # rad/s at full speed
    phase = rng.uniform(0, 1, rows) * period
    offs = offsets(ball_phase, d_g, period)
    budget, inside = unknown(rows, nb)
    out = np.empty(kernel.MAX_BREAKS)
    u_left, u_right = np.empty(nb), np.empty(nb)
    carried = checked = breaks_seen = 0
    third = samples // 3
    for j in range(samples):
        # Speed 0 -> 1 -> 0 -> 1 over the three thirds, with its slope within the sample.
        t = (j % third) / third
        up = (j // third) != 1
        speed, slope = (t, 1.0) if up else (1.0 - t, -1.0)
        rate = top * speed
        curv = top * slope / (third * h)
        if j % kernel.BUDGET_SAMPLES == 0:
            budget[:] = -1.0
        carried += np.count_nonzero(budget > 0)
        checked += rows * nb
        n, near = kernel._breaks(h, nb, ball_phase, phase, rate, curv, bearing, ball, d_g,
                                 period, width, offs, out, budget, inside)
        # The count of balls not passed over, which lets the kernel keep a sample's drops.
        assert near == relevant_not_passed_over(budget, ball, rate, curv, h), j
        assert near > 0 or n == 0
        assert out[:n].tolist() == exact_breaks(h, nb, ball_phase, phase, rate, curv, ball,
                                                d_g, period, width), j
        breaks_seen += n
        edges = [0.0, *out[:n], h]
        for a, b in zip(edges, edges[1:]):
            if b <= a:
                continue
            tau = a + 0.5 * (b - a)
            kernel._set_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, d_g,
                              period, width, u, offs, u_left, u_right, budget, inside)
            want = exact_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, d_g,
                               period, width, u)
            assert np.array_equal(u_left, want[0]) and np.array_equal(u_right, want[1]), j
        for k in range(rows):                 # as advance moves and wraps them
            r1 = phase[k] + h * (rate[k] + 0.5 * curv[k] * h)
            while r1 < 0.0:
                r1 += period[k]
            while r1 >= period[k]:
                r1 -= period[k]
            phase[k] = r1
    assert breaks_seen > 1500
    assert carried > 0.5 * checked, carried / checked


def test_the_short_angle_step_is_cos_and_sin_to_rounding():
    rng = np.random.default_rng(3)
    for theta0, d in zip(rng.uniform(0, 2 * np.pi, 400), rng.uniform(-0.0199, 0.0199, 400)):
        c, s = kernel._rotate(math.cos(theta0), math.sin(theta0), theta0, d)
        assert abs(c - math.cos(theta0 + d)) < 1e-15 and abs(s - math.sin(theta0 + d)) < 1e-15
    c, s = kernel._rotate(math.cos(1.0), math.sin(1.0), 1.0, 0.5)   # a long step: libm's
    assert (c, s) == (math.cos(1.5), math.sin(1.5))


def test_each_segment_gets_the_drops_of_the_windows_open_at_its_middle():
    """Per ball, a drop while its phase at tau (phase + rate tau + curv tau^2 / 2, plus its
    own offset) lies in [0, width] mod the period; on its bearing only, the largest of
    the rows that cover it, and for a ball row on that one ball only."""
    rng = np.random.default_rng(8)
    nb = 8
    ball_phase = 2 * math.pi * np.arange(nb) / nb
    hits = 0
    for _ in range(200):
        rows = 4
        period = rng.choice([math.pi, 2 * math.pi], rows)
        width = rng.uniform(0.2, 1.5, rows)
        phase = rng.uniform(0, 1, rows) * period
        rate = rng.uniform(-3e4, 3e4, rows)
        curv = rng.uniform(-1e8, 1e8, rows)
        bearing = rng.integers(0, 2, rows).astype(np.int64)
        ball = np.where(rng.random(rows) < 0.5, -1, rng.integers(0, nb, rows)).astype(np.int64)
        g = np.where(period < 4, 0.0, 1.0)
        u = rng.uniform(1e-6, 5e-6, rows)
        tau = rng.uniform(0, 1 / FS)
        u_left, u_right = np.full(nb, 9.0), np.full(nb, 9.0)
        kernel._set_drops(tau, nb, ball_phase, phase, rate, curv, bearing, ball, g, period,
                          width, u, offsets(ball_phase, g, period), u_left, u_right,
                          *unknown(rows, nb))
        want = np.zeros((2, nb))
        for k in range(rows):
            for i in range(nb):
                if ball[k] >= 0 and ball[k] != i:
                    continue
                rho = phase[k] + rate[k] * tau + 0.5 * curv[k] * tau ** 2 + g[k] * ball_phase[i]
                if np.mod(rho, period[k]) <= width[k]:
                    want[bearing[k], i] = max(want[bearing[k], i], u[k])
        assert np.array_equal(u_left, want[0]) and np.array_equal(u_right, want[1])
        hits += np.count_nonzero(want)
    assert hits > 300


def test_angles_inside_a_sample_follow_the_speed_quadratic():
    rng = np.random.default_rng(11)
    nb = 8
    co = np.cos(2 * math.pi * np.arange(nb) / nb)
    so = np.sin(2 * math.pi * np.arange(nb) / nb)
    c, s = np.empty(nb), np.empty(nb)
    for _ in range(200):
        phi0, phic0 = rng.uniform(0, 2 * math.pi, 2)
        w0, a0 = rng.uniform(0, 1000), rng.uniform(-1e6, 1e6)
        wc0, ac0 = 0.38 * w0, 0.38 * a0
        tau = rng.uniform(0, 1 / FS)
        cph, sph, w = kernel._trig_at(tau, phi0, math.cos(phi0), math.sin(phi0), w0, a0,
                                      phic0, math.cos(phic0), math.sin(phic0), wc0, ac0,
                                      co, so, c, s, nb)
        phi = phi0 + w0 * tau + 0.5 * a0 * tau ** 2
        cage = phic0 + wc0 * tau + 0.5 * ac0 * tau ** 2 + 2 * math.pi * np.arange(nb) / nb
        assert abs(cph - math.cos(phi)) < 1e-15 and abs(sph - math.sin(phi)) < 1e-15
        assert w == pytest.approx(w0 + a0 * tau, rel=1e-15, abs=1e-12)
        assert np.max(np.abs(c - np.cos(cage))) < 2e-15 and np.max(np.abs(s - np.sin(cage))) < 2e-15


def test_unbalance_and_static_load_under_angular_acceleration():
    """The disk feels -m_p r_u'' of its eccentric mass plus the static load (N)."""
    cfg = paper_config(**{"rotor.external_load_x": 35.0, "rotor.external_load_y": -20.0})
    model = Session(cfg).model
    r = model.rotor
    y = np.zeros(12)
    y[2], y[3] = 3e-6, -2e-6                     # the disk off centre, journals in clearance
    phi0, w, alpha = 0.7, 250.0, 4000.0
    dy, _ = model.derivative(y, phi=phi0, w=w, alpha=alpha)

    def mass_position(t):
        phi = phi0 + w * t + 0.5 * alpha * t * t
        return r.eccentricity * np.array([math.cos(phi), math.sin(phi)])

    h = 1e-5
    accel = (mass_position(h) - 2 * mass_position(0) + mass_position(-h)) / h ** 2
    unbalance = -r.disk_mass * accel
    k, cp = r.shaft_stiffness, r.disk_damping
    spring = -k * (2 * y[2:4] - y[0:2] - y[4:6])
    expected = (unbalance + np.array([35.0, -20.0]) + spring) / r.disk_mass \
        - np.array([0.0, r.gravity])
    assert dy[8:10] == pytest.approx(expected, rel=1e-6)
    assert np.all(dy[6:8] == -k * (y[0:2] - y[2:4]) / r.bearing_mass_right
                  - np.array([0.0, r.gravity]))


def run_kernel(session, w0, a, n):
    """Call the kernel for n samples of a constant-acceleration ramp from w0 (rad/s)."""
    t = session._table
    w = w0 + a * np.arange(n) / FS
    wc = w * session._cage_ratio
    angles = kernel.fresh_angles()
    angles[:2] = 5.9, 6.1
    phase = t.phases_at(angles)
    start = phase.copy()
    out = np.empty((n, kernel.N_OUT))
    y = session.state.copy()
    kernel.advance(y, angles, phase, float(FS), w, np.full(n, a), wc,
                   np.full(n, a * session._cage_ratio), session.model.params,
                   session.model.ball_count, session.model.ball_cos, session.model.ball_sin,
                   *t.columns, session.config.sampling.max_step, out,
                   session._no_balls, session._no_hits, session._no_depths)
    return start, angles, phase, out


def test_a_ramp_moves_angles_and_window_phases_along_exact_quadratics():
    cfg = load_config(ROOT / "config" / "ball_jis6306.yaml", {
        "fault.additional": ["inner left 3e-4", "outer left 3e-4 angle=4.712"]})
    session = Session(cfg)
    n, w0, a = 24000, 200.0, 300.0              # 0.5 s from 200 to 350 rad/s
    start, angles, phase, out = run_kernel(session, w0, a, n)
    t_end = n / FS
    shaft = 5.9 + w0 * t_end + 0.5 * a * t_end ** 2
    cage = 6.1 + session._cage_ratio * (w0 * t_end + 0.5 * a * t_end ** 2)
    assert angles[2] == math.floor(shaft / (2 * math.pi))
    assert angles[3] == math.floor(cage / (2 * math.pi))
    assert angles[0] == pytest.approx(math.fmod(shaft, 2 * math.pi), abs=1e-9)
    assert angles[1] == pytest.approx(math.fmod(cage, 2 * math.pi), abs=1e-9)
    t = session._table
    travel = t.coef_shaft * (w0 * t_end + 0.5 * a * t_end ** 2) \
        + t.coef_cage * session._cage_ratio * (w0 * t_end + 0.5 * a * t_end ** 2)
    assert np.all((phase >= 0) & (phase < t.period))
    diff = np.mod(phase - (start + travel) + t.period / 2, t.period) - t.period / 2
    assert np.max(np.abs(diff)) < 1e-9
    # The rows the kernel writes: the speed and the unwrapped shaft angle at each sample.
    tk = np.arange(n) / FS
    assert out[:, kernel.OUT["shaft_speed"]] == pytest.approx(w0 + a * tk, rel=1e-12)
    assert out[:, kernel.OUT["shaft_angle"]] == pytest.approx(
        5.9 + w0 * tk + 0.5 * a * tk ** 2, rel=1e-12, abs=1e-9)


def test_drops_switch_exactly_at_the_window_edges_during_a_ramp():
    """An outer defect under the ball at 6 o'clock: a huge drop unloads the bearing
    while a ball is in the window; the force must fall and recover within one sample
    of the edge times computed from theory for the ramping cage angle."""
    cfg = paper_config(**{"fault.type": "outer", "fault.start_angle": 3 * math.pi / 2,
                          "fault.diameter": 1.5e-3, "fault.depth": 1e-3})
    session = Session(cfg)
    n, w0, a = 12000, 150.0, 400.0
    _, _, _, out = run_kernel(session, w0, a, n)
    t = session._table
    ratio = session._cage_ratio
    tk = np.arange(n) / FS
    cage = 6.1 + ratio * (w0 * tk + 0.5 * a * tk ** 2)      # unwrapped cage angle
    beta = t.width[0]
    inside = np.zeros(n, bool)
    for i in range(session.model.ball_count):
        rho = np.mod(cage + 2 * math.pi * i / session.model.ball_count - 3 * math.pi / 2,
                     2 * math.pi)
        inside |= rho <= beta
    assert 20 <= np.count_nonzero(np.diff(inside.astype(int)) == 1) <= 40
    # A ball entering or leaving the window changes the contact force at once, which
    # the journal's vertical acceleration shows as a jump at each edge and nowhere else.
    ay = out[:, kernel.OUT["ay_right"]]
    jumps = np.abs(np.diff(ay))
    big = np.flatnonzero(jumps > 20 * np.median(jumps))
    edges = np.flatnonzero(np.diff(inside.astype(int)) != 0)
    assert big.size > 0
    assert np.all(np.min(np.abs(big[:, None] - edges[None, :]), axis=1) <= 1)


def test_every_output_column_holds_what_its_name_says():
    cfg = paper_config(**{"rotor.bearing_mass_left": 6.0, "rotor.bearing_mass_right": 3.0})
    session = Session(cfg)
    assert sorted(kernel.OUT.values()) == list(range(kernel.N_OUT))
    start, angles, phase, out = run_kernel(session, 300.0, 0.0, 1)
    y0 = session.state
    dy, force = session.model.derivative(y0, phi=5.9, phic=6.1, w=300.0)
    row = out[0]
    O = kernel.OUT
    names = ["x_right", "y_right", "x_disk", "y_disk", "x_left", "y_left"]
    for i, name in enumerate(names):
        assert row[O[name]] == y0[i]
        assert row[O["v" + name]] == y0[6 + i]
        assert row[O["a" + name]] == pytest.approx(dy[6 + i], rel=1e-9, abs=1e-9)
    for i, name in enumerate(["fx_left", "fy_left", "fx_right", "fy_right"]):
        assert row[O[name]] == pytest.approx(force[i], rel=1e-12)
    assert (row[O["shaft_angle"]], row[O["shaft_speed"]], row[O["cage_angle"]]) == (
        5.9, 300.0, 6.1)


@pytest.mark.parametrize("divisor,per_sample", [(1.0, 1), (2.0, 2), (2.5, 3)])
def test_the_step_count_is_the_samples_times_the_steps_each_needs(divisor, per_sample):
    """Without defects every sample is one segment of h, cut into ceil(h / max_step) steps
    (exactly 2 when max_step is exactly h / 2)."""
    cfg = paper_config(fault__type="none", sampling__max_step=1 / FS / divisor)
    session = Session(cfg)
    session.advance(960)
    assert session.steps == 960 * per_sample


def test_a_defect_given_twice_runs_as_the_same_defect_once():
    """Two rows with one window: every edge comes twice, the segments between the twins
    have no length, and the run is the run with one row."""
    from bearing_sim_ros.physics.defects import format_defect

    once = Session(paper_config())
    twice = Session(paper_config(fault__additional=[format_defect(once.faults[0].defect)]))
    assert len(twice._table) == 2 and twice.faults[0].defect == twice.faults[1].defect
    a = concatenate([once.advance() for _ in range(12)])
    b = concatenate([twice.advance() for _ in range(12)])
    for name in ("right/displacement", "right/force", "left/velocity"):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-9 * np.max(np.abs(a[name])), name


def test_a_phase_that_lands_a_rounding_below_zero_wraps_to_zero_not_to_the_period():
    cfg = paper_config()                        # one inner row, moving backwards
    session = Session(cfg)
    t = session._table
    w = np.full(1, 300.0)
    wc = w * session._cage_ratio
    step = (t.coef_shaft[0] * 300.0 + t.coef_cage[0] * wc[0]) / FS     # < 0
    for tiny in (1e-17, 3e-17, 1e-16):
        phase = np.array([-step - tiny])        # lands at -tiny, which + 2 pi rounds to 2 pi
        kernel.advance(session.state.copy(), kernel.fresh_angles(), phase, float(FS), w, np.zeros(1), wc,
                       np.zeros(1), session.model.params, session.model.ball_count,
                       session.model.ball_cos, session.model.ball_sin, *t.columns,
                       cfg.sampling.max_step, np.empty((1, kernel.N_OUT)),
                       session._no_balls, session._no_hits, session._no_depths)
        assert 0.0 <= phase[0] < t.period[0]
