"""Compiled stepping kernel: 6-DOF rotor on two Hertzian ball bearings.

State layout (SI): ``y = [xR, yR, xp, yp, xL, yL, and their six velocities]``
(m, m/s), as in the paper's equations; angles are kept apart as
``angles = [phi, phi_c, shaft revolutions, cage revolutions, cos phi, sin phi,
cos phi_c, sin phi_c, samples to the next anchor]`` with phi, phi_c wrapped to
[0, 2 pi) (see ``N_ANGLES``).

The cosines and sines of the two angles at each sample start are carried as
state: each sample rotates them by the sample's increment (the same Taylor
rotation the RK4 stages use within a sample) instead of calling libm four
times. They are anchored again, from libm, whenever an angle wraps and at least
every ``ANCHOR_SAMPLES`` samples, so they stay within some 1e-13 of libm's
values of the stored angles (each sample's stored angle rounds by half an ulp of
2 pi). Being state, they keep the numbers independent of where a block starts.

Each defect row also carries its own window phase ``rho = A phi + B phi_c + C``
as state, wrapped to [0, P) on its own. The phase must be a continuous function
of time whatever its coefficients: recomputing it from the wrapped angles is
right only for integer A and B, and a ball row's spin factor is not an integer,
so every shaft or cage wrap would shift its window by ``spin 2 pi mod pi``.
Advancing the phase by its own rate, ``A w + B w_c``, never wraps the angles
into it.

The clearance drop ``u_i`` of a defect switches on and off at times that
depend only on the shaft and cage angles. Within one output sample the speed
is linear in time, so both angles are exact quadratics and every window edge
is the root of a quadratic. The kernel finds those roots, splits the sample
at them and integrates each piece with classical RK4 at steps no longer than
``h_max``. Nothing discontinuous is ever stepped across, which is why a 10 µs
step resolves a 34 µs defect passage.

Per-sample arithmetic never depends on where a block starts, so any chunking
of a run is bit-identical to one long call.
"""

from __future__ import annotations

import math
import os


def _cache_dir_fallback() -> None:
    """Compiled code is cached beside this file; use a user cache if that is read-only."""
    here = os.path.dirname(os.path.abspath(__file__))
    if "NUMBA_CACHE_DIR" not in os.environ and not os.access(here, os.W_OK):
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                ".cache")
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(base, "bearing_sim_ros", "numba")


_cache_dir_fallback()

import numpy as np  # noqa: E402
from .compiled import lazy_njit  # noqa: E402  (numba itself loads at the first call)

__all__ = ["advance", "rhs_forces", "fresh_angles", "N_ANGLES", "N_OUT", "OUT", "P"]

# Every kernel function is compiled with numpy's error model: a division by zero gives
# inf or nan, as in numpy, instead of a test and a Python exception on every division.
# Those tests cost some 40 % of the kernel's time (bench_offline.py); the divisors are
# masses, periods, rates and steps that the configuration checks are positive, and
# _root tests its one data-dependent divisor itself. The numbers are the same bit for bit.
jit = lazy_njit(cache=True, error_model="numpy")
inline_jit = lazy_njit(cache=True, error_model="numpy", inline="always")

TWO_PI = 2.0 * math.pi
MAX_BREAKS = 512
# Samples between fresh distances in _breaks (its budgets start again from -1).
BUDGET_SAMPLES = 64
# Samples at most between two libm anchors of the carried cosines and sines.
ANCHOR_SAMPLES = 64.0
#: Entries of the ``angles`` state (see the module docstring).
N_ANGLES = 9

# Layout of the packed parameter vector.
P = dict(m_right=0, m_left=1, m_disk=2, k=3, c_bearing=4, c_disk=5, e=6, g=7, gamma=8,
         kb_left=9, kb_right=10, load_x=11, load_y=12)
N_PARAMS = len(P)

# Output columns per sample.
OUT = dict(
    x_right=0, y_right=1, x_disk=2, y_disk=3, x_left=4, y_left=5,
    vx_right=6, vy_right=7, vx_disk=8, vy_disk=9, vx_left=10, vy_left=11,
    ax_right=12, ay_right=13, ax_disk=14, ay_disk=15, ax_left=16, ay_left=17,
    fx_left=18, fy_left=19, fx_right=20, fy_right=21, shaft_angle=22, shaft_speed=23,
    cage_angle=24, shaft_cos=25, shaft_sin=26, cage_cos=27, cage_sin=28,
)
N_OUT = len(OUT)

# Rows of the optional per-ball output (``advance``'s ``balls``), per sample and ball:
# each bearing's drop in effect (m) from defects on the fixed outer race, and from those
# that reach it through a rolling element (inner race, ball). The transmission path
# (``path.py``) reads them.
BALL_ROWS = dict(drop_outer_left=0, drop_rolling_left=1, drop_outer_right=2,
                 drop_rolling_right=3)
N_BALL_ROWS = len(BALL_ROWS)


@inline_jit
def _contact(x, y, c, s, gamma, kb, u, nb):
    """Total Hertz force (N) of one bearing: -sum kb [x c + y s - gamma - u]_+^1.5 (c, s)."""
    fx = 0.0
    fy = 0.0
    for i in range(nb):
        d = x * c[i] + y * s[i] - gamma - u[i]
        if d > 0.0:
            f = kb * d * math.sqrt(d)
            fx -= f * c[i]
            fy -= f * s[i]
    return fx, fy


def fresh_angles() -> np.ndarray:
    """The angle state of a rig at angle 0, its first anchor due (``N_ANGLES`` entries)."""
    return np.zeros(N_ANGLES)


@inline_jit
def _scalars(p):
    """What ``_rhs`` reads of the parameters, as one tuple of numbers, made once per call:
    m_disk, k, c_bearing, c_disk, e, g, gamma, kb_left, kb_right, load_x, load_y, and
    1 / mass (1/kg) of the right journal, the disk and the left journal (a
    multiplication costs a fraction of a division). Numbers held so stay in registers
    across the right-hand sides, where reading them from ``p`` again after every store
    took some 4 % of the kernel's time; the arithmetic is the same."""
    return (p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12],
            1.0 / p[0], 1.0 / p[2], 1.0 / p[1])


# _rhs, _set_drops and _breaks are inlined into advance: each call passed a dozen arrays
# (several machine words each), and for _rhs, four times a step, that cost about a fifth
# of the kernel's time; inlined, the numbers are the same to the last bit.
@inline_jit
def _rhs(y, c, s, u_left, u_right, cph, sph, w, alpha, sc, nb, dy, force):
    """Time derivative of ``y`` into ``dy``; bearing forces (N) into ``force``.

    ``sc`` holds the parameters as ``_scalars`` gives them, worked out once per call."""
    m_p = sc[0]
    k = sc[1]
    cb = sc[2]
    cp = sc[3]
    e = sc[4]
    g = sc[5]
    gamma = sc[6]
    x_r, y_r, x_p, y_p, x_l, y_l = y[0], y[1], y[2], y[3], y[4], y[5]
    fx_l, fy_l = _contact(x_l, y_l, c, s, gamma, sc[7], u_left, nb)
    fx_r, fy_r = _contact(x_r, y_r, c, s, gamma, sc[8], u_right, nb)
    # Unbalance m_p e (w^2 cos phi + alpha sin phi, w^2 sin phi - alpha cos phi).
    radial = m_p * e * w * w
    tangential = m_p * e * alpha
    fu_x = radial * cph + tangential * sph
    fu_y = radial * sph - tangential * cph
    for i in range(6):
        dy[i] = y[6 + i]
    i_r = sc[11]
    i_p = sc[12]
    i_l = sc[13]
    dy[6] = (fx_r - cb * y[6] - k * (x_r - x_p)) * i_r
    dy[7] = (fy_r - cb * y[7] - k * (y_r - y_p)) * i_r - g
    dy[8] = (fu_x + sc[9] - cp * y[8] - k * (2.0 * x_p - x_r - x_l)) * i_p
    dy[9] = (fu_y + sc[10] - cp * y[9] - k * (2.0 * y_p - y_r - y_l)) * i_p - g
    dy[10] = (fx_l - cb * y[10] - k * (x_l - x_p)) * i_l
    dy[11] = (fy_l - cb * y[11] - k * (y_l - y_p)) * i_l - g
    force[0] = fx_l
    force[1] = fy_l
    force[2] = fx_r
    force[3] = fy_r


@inline_jit
def _rotate(c0, s0, theta0, d):
    """cos and sin of theta0 + d, given c0 = cos(theta0), s0 = sin(theta0).

    Within one sample the increment d is tiny, and a Taylor series (exact to
    double precision for |d| < 0.02) is far cheaper than libm.
    """
    if abs(d) < 0.02:
        d2 = d * d
        cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
        sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
        return c0 * cd - s0 * sd, s0 * cd + c0 * sd
    return math.cos(theta0 + d), math.sin(theta0 + d)


@inline_jit
def _trig_at(tau, phi0, cph0, sph0, w0, a0, phic0, cc0, sc0, wc0, ac0, co, so, c, s, nb):
    """Ball cos/sin into c, s; returns (cos phi, sin phi, w) at tau into the sample."""
    cc, sc = _rotate(cc0, sc0, phic0, tau * (wc0 + 0.5 * ac0 * tau))
    for i in range(nb):
        c[i] = cc * co[i] - sc * so[i]
        s[i] = sc * co[i] + cc * so[i]
    cph, sph = _rotate(cph0, sph0, phi0, tau * (w0 + 0.5 * a0 * tau))
    return cph, sph, w0 + a0 * tau


@inline_jit
def _offsets(ball_phase, d_g, d_p, offs):
    """``offs[k, i]``: ball i's offset ``d_g[k] ball_phase[i]`` modulo row k's period (rad).

    With it, a ball's window phase modulo the period is the row's plus the offset,
    less a period where the sum passes it: good to rounding (some 1e-15 rad), which
    is all ``_near_edge`` needs to rule a window edge out.
    """
    for k in range(d_g.size):
        period = d_p[k]
        for i in range(ball_phase.size):
            x = d_g[k] * ball_phase[i]
            offs[k, i] = x - period * math.floor(x / period)


@inline_jit
def _fold(m, period):
    """``m`` (a little outside [0, 2 period) at most) brought into [0, period)."""
    while m >= period:
        m -= period
    while m < 0.0:
        m += period
    return m


@inline_jit
def _edge_distance(m, width, period):
    """Distance (rad) round the circle of ``period`` from ``m`` to the nearer window edge."""
    a = abs(m)
    a = min(a, period - a)
    b = abs(m - width)
    b = min(b, period - b)
    return min(a, b)


@inline_jit
def _slack(d_g, period):
    """A margin (rad) far above the rounding of a phase made as ``_offsets`` makes it and of
    the exact reduction (both some 1e-15 of the phase's size), far below any step."""
    return 1e-11 * (period + abs(d_g) * TWO_PI + 1.0)


@inline_jit
def _set_drops(tau, nb, ball_phase, phase, rate, curv, d_bearing, d_ball, d_g, d_p, d_w, d_u,
               offs, u_left, u_right, budget, inside):
    """Fill per-ball compression drops (m) valid on a segment containing ``tau``.

    A ball is in its window when its phase modulo the period is at most the width.
    For a ball ``_breaks`` passed over in this sample (``budget > 0``), ``inside``
    says so. Otherwise the phase from ``offs`` decides where it lies clear of both
    edges (almost always); within ``_slack`` of one, the exact reduction of the
    ball's own phase does, so the answer is the exact one's either way.
    """
    for i in range(nb):
        u_left[i] = 0.0
        u_right[i] = 0.0
    for k in range(d_bearing.size):
        base = phase[k] + tau * (rate[k] + 0.5 * curv[k] * tau)
        period = d_p[k]
        width = d_w[k]
        slack = _slack(d_g[k], period)
        for i in range(nb):
            if d_ball[k] >= 0 and d_ball[k] != i:
                continue
            if budget[k, i] > 0.0:
                hit = inside[k, i]
            else:
                m = _fold(base + offs[k, i], period)
                if _edge_distance(m, width, period) <= slack:
                    rho = base + d_g[k] * ball_phase[i]
                    m = rho - period * math.floor(rho / period)
                hit = m <= width
            if hit:
                if d_bearing[k] == 0:
                    if d_u[k] > u_left[i]:
                        u_left[i] = d_u[k]
                elif d_u[k] > u_right[i]:
                    u_right[i] = d_u[k]


@inline_jit
def _ball_rows(nb, tau, ball_phase, phase, rate, curv, d_bearing, d_ball, d_a, d_g, d_p, d_w,
               d_u, row):
    """One sample's per-ball drops (see ``BALL_ROWS``), valid at ``tau``.

    The drops are those ``_set_drops`` gives, split by where the defect sits: a row
    with no shaft term (``d_a == 0``) is fixed to the outer race; the others turn with
    the shaft or a ball and reach the outer race through a rolling element.
    """
    for r in range(4):
        for i in range(nb):
            row[r, i] = 0.0
    for k in range(d_bearing.size):
        base = phase[k] + tau * (rate[k] + 0.5 * curv[k] * tau)
        period = d_p[k]
        r = (0 if d_a[k] == 0.0 else 1) + (2 if d_bearing[k] == 1 else 0)
        for i in range(nb):
            if d_ball[k] >= 0 and d_ball[k] != i:
                continue
            rho = base + d_g[k] * ball_phase[i]
            m = rho - period * math.floor(rho / period)
            if m <= d_w[k] and d_u[k] > row[r, i]:
                row[r, i] = d_u[k]


@inline_jit
def _root(r0, r1, rb, ra, level):
    """Time at which rho(tau) = r0 + rb tau + ra tau^2 / 2 reaches ``level`` (stable form)."""
    c0 = r0 - level
    disc = rb * rb - 2.0 * ra * c0
    if disc < 0.0:
        disc = 0.0
    sq = math.sqrt(disc)
    den = rb + sq if r1 > r0 else rb - sq
    if den == 0.0:
        return -1.0
    return -2.0 * c0 / den


@inline_jit
def _breaks(h, nb, ball_phase, phase, rate, curv, d_bearing, d_ball, d_g, d_p, d_w, offs, out,
            budget, inside):
    """Times in (0, h) at which any defect window opens or closes; sorted into ``out``.

    Row k's phase over the sample is ``phase[k] + rate[k] tau + curv[k] tau^2 / 2``
    (``phase[k]`` in [0, period)). A ball whose phase from ``offs`` lies farther
    than its step (and a ``_slack``) from both edges crosses neither in this sample
    and is passed over: most balls in most samples. The others are solved exactly.

    ``budget[k, i]`` carries a lower bound of that distance from sample to sample:
    the distance last computed, less every step since (a phase moves by its step in
    a sample, so its distance to an edge shrinks by that much at most). While it
    exceeds the sample's reach the ball is passed over without the reduction. The
    caller sets it to -1 (unknown) at least every ``BUDGET_SAMPLES`` samples, so
    the rounding a bound gathers stays some 1e-13 of the phase, under the slack.
    After the call, ``budget[k, i] > 0`` says the ball was passed over in this
    sample: it stays on one side of both edges throughout, the side ``inside[k, i]``
    (in the window or not) noted when its distance was computed.

    Returns:
        (number of times in ``out``, number of balls not passed over): with none,
        every ball stays on its side of every edge over the whole sample.
    """
    n = 0
    near = 0
    for k in range(d_bearing.size):
        ra = curv[k]                              # rho''
        rb = rate[k]                              # rho'(0)
        period = d_p[k]
        width = d_w[k]
        base = phase[k]
        step = h * (rb + 0.5 * ra * h)
        if step == 0.0:
            for i in range(nb):
                budget[k, i] = -1.0             # _set_drops reduces them itself
            near += 1
            continue
        reach = abs(step) + _slack(d_g[k], period)
        for i in range(nb):
            if d_ball[k] >= 0 and d_ball[k] != i:
                continue
            if budget[k, i] > reach:
                budget[k, i] -= abs(step)
                continue
            m = _fold(base + offs[k, i], period)
            distance = _edge_distance(m, width, period)
            if distance > reach:
                budget[k, i] = distance - abs(step)
                inside[k, i] = m <= width
                continue
            budget[k, i] = -1.0
            near += 1
            r0 = base + d_g[k] * ball_phase[i]
            r1 = r0 + step
            lo = min(r0, r1)
            hi = max(r0, r1)
            span = hi - lo
            m_lo = lo - period * math.floor(lo / period)   # lo modulo the period
            # Levels 0 and width (mod period) lying in [lo, hi]; one floor per ball.
            for edge in (0.0, width):
                gap = edge - m_lo
                if gap < 0.0:
                    gap += period
                while gap <= span:
                    tau = _root(r0, r1, rb, ra, lo + gap)
                    if 0.0 < tau < h and n < out.size:
                        out[n] = tau
                        n += 1
                    gap += period
    # Insertion sort: n is a handful.
    for i in range(1, n):
        v = out[i]
        j = i - 1
        while j >= 0 and out[j] > v:
            out[j + 1] = out[j]
            j -= 1
        out[j + 1] = v
    return n, near


@jit
def advance(y, angles, phase, fs, w, acc, wc, accc, p, nb, co, so, d_bearing, d_ball, d_a, d_b,
            d_g, d_p, d_w, d_u, h_max, out, balls, hits, depth):
    """Advance ``len(w)`` output samples in place; write sample rows into ``out``.

    Args:
        y: state (12,), updated in place.
        angles: [phi, phi_c, shaft revolutions, cage revolutions, cos phi, sin phi,
            cos phi_c, sin phi_c, samples to the next anchor] (rad, rad, count,
            count, 1, 1, 1, 1, count), updated in place (``N_ANGLES`` entries; a
            count of 0 or less anchors the cosines and sines at the next sample).
        phase: window phase of each defect row (rad, in [0, period)), updated in
            place (see ``defects.DefectTable.phases_at``).
        fs: output sample rate (Hz).
        w, acc: shaft speed at each sample start (rad/s) and its constant
            acceleration over the sample (rad/s^2).
        wc, accc: the same for the cage.
        p: packed parameters (see ``P``); nb: ball count.
        co, so: cos/sin of the ball offsets 2 pi i / nb.
        d_*: defect table columns (see ``defects.DefectTable``); the offset C
            lives in ``phase``.
        h_max: largest internal step (s).
        out: (n, N_OUT) rows, the state at each sample start.
        balls: (n, N_BALL_ROWS, nb) per-ball rows at each sample start (see
            ``BALL_ROWS``), or an array with no rows to skip them; written only
            for the samples where ``hits`` is 1 (where any is not 0).
        hits: (n,) 1 where a sample's ball rows were written, else 0 (all its
            rows are zero); with ``balls``, or an array with no rows.
        depth: (n, rows) share of each row's drop in effect over each sample
            (a ball spall partly off the rolling track, ``intermittency.py``),
            or an array with no rows for the full drops throughout.

    Returns:
        Number of RK4 steps taken (a work counter).
    """
    if angles.size < N_ANGLES:
        raise ValueError("angles: needs N_ANGLES entries")
    n = w.size
    h = 1.0 / fs
    sc = _scalars(p)
    c = np.empty(nb)
    s = np.empty(nb)
    u_l = np.zeros(nb)
    u_r = np.zeros(nb)
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    tmp = np.empty(12)
    force = np.empty(4)
    brk = np.empty(MAX_BREAKS)
    ball_phase = TWO_PI * np.arange(nb) / nb
    rows = d_bearing.size
    offs = np.empty((rows, nb))
    _offsets(ball_phase, d_g, d_p, offs)
    budget = np.empty((rows, nb))
    inside = np.zeros((rows, nb), dtype=np.bool_)
    rate = np.empty(rows)
    curv = np.empty(rows)
    drop = d_u.copy()
    gated = depth.shape[0] > 0
    far_before = False          # the drops in u_l, u_r are not yet any sample's
    steps = 0
    for j in range(n):
        phi0 = angles[0]
        phic0 = angles[1]
        w0 = w[j]
        a0 = acc[j]
        wc0 = wc[j]
        ac0 = accc[j]
        if angles[8] <= 0.0:
            angles[4] = math.cos(phi0)
            angles[5] = math.sin(phi0)
            angles[6] = math.cos(phic0)
            angles[7] = math.sin(phic0)
            angles[8] = ANCHOR_SAMPLES
        cph0 = angles[4]
        sph0 = angles[5]
        cc0 = angles[6]
        sc0 = angles[7]
        for k in range(rows):
            rate[k] = d_a[k] * w0 + d_b[k] * wc0
            curv[k] = d_a[k] * a0 + d_b[k] * ac0
            if gated:
                drop[k] = d_u[k] * depth[j, k]
        if j % BUDGET_SAMPLES == 0:
            for k in range(rows):
                for i in range(nb):
                    budget[k, i] = -1.0
        nbrk, near = _breaks(h, nb, ball_phase, phase, rate, curv, d_bearing, d_ball, d_g, d_p,
                             d_w, offs, brk, budget, inside)
        # Every ball on its side of every edge over this sample and the last: the last
        # sample's drops hold throughout this one (without depths, which change).
        keep = near == 0 and far_before and not gated
        far_before = near == 0
        t_a = 0.0
        first = True
        for b in range(nbrk + 1):
            t_b = brk[b] if b < nbrk else h
            seg = t_b - t_a
            if seg <= 0.0:
                continue
            if not keep:
                _set_drops(t_a + 0.5 * seg, nb, ball_phase, phase, rate, curv, d_bearing,
                           d_ball, d_g, d_p, d_w, drop, offs, u_l, u_r, budget, inside)
            m = int(math.ceil(seg / h_max - 1e-9))
            if m < 1:
                m = 1
            dt = seg / m
            for q in range(m):
                t0 = t_a + q * dt
                cph, sph, ww = _trig_at(t0, phi0, cph0, sph0, w0, a0, phic0, cc0, sc0, wc0, ac0, co,
                                         so, c, s, nb)
                _rhs(y, c, s, u_l, u_r, cph, sph, ww, a0, sc, nb, k1, force)
                if first:
                    # The sample row: state, acceleration and forces at the sample start.
                    row = out[j]
                    for i in range(12):
                        row[i] = y[i]
                    for i in range(6):
                        row[12 + i] = k1[6 + i]
                    for i in range(4):
                        row[18 + i] = force[i]
                    row[22] = angles[2] * TWO_PI + phi0
                    row[23] = w0
                    row[24] = phic0
                    row[25] = cph0
                    row[26] = sph0
                    row[27] = cc0
                    row[28] = sc0
                    if balls.shape[0] > 0:
                        # The same drops as u_l, u_r (same midpoint), split by race; where
                        # no ball has any (most samples), only the flag to write.
                        hit = False
                        for i in range(nb):
                            if u_l[i] != 0.0 or u_r[i] != 0.0:
                                hit = True
                        if hit:
                            _ball_rows(nb, t_a + 0.5 * seg, ball_phase, phase, rate, curv,
                                       d_bearing, d_ball, d_a, d_g, d_p, d_w, drop, balls[j])
                        hits[j] = 1 if hit else 0
                    first = False
                cph, sph, ww = _trig_at(t0 + 0.5 * dt, phi0, cph0, sph0, w0, a0, phic0, cc0, sc0,
                                         wc0, ac0, co, so, c, s, nb)
                for i in range(12):
                    tmp[i] = y[i] + 0.5 * dt * k1[i]
                _rhs(tmp, c, s, u_l, u_r, cph, sph, ww, a0, sc, nb, k2, force)
                for i in range(12):
                    tmp[i] = y[i] + 0.5 * dt * k2[i]
                _rhs(tmp, c, s, u_l, u_r, cph, sph, ww, a0, sc, nb, k3, force)
                cph, sph, ww = _trig_at(t0 + dt, phi0, cph0, sph0, w0, a0, phic0, cc0, sc0, wc0,
                                         ac0, co, so, c, s, nb)
                for i in range(12):
                    tmp[i] = y[i] + dt * k3[i]
                _rhs(tmp, c, s, u_l, u_r, cph, sph, ww, a0, sc, nb, k4, force)
                for i in range(12):
                    y[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
                steps += 1
            t_a = t_b
        # Angles at the next sample start, wrapped exactly (Sterbenz) to [0, 2 pi);
        # their cosines and sines rotated on, and anchored again after a wrap.
        dphi = h * (w0 + 0.5 * a0 * h)
        dphic = h * (wc0 + 0.5 * ac0 * h)
        phi1 = phi0 + dphi
        phic1 = phic0 + dphic
        angles[4], angles[5] = _rotate(cph0, sph0, phi0, dphi)
        angles[6], angles[7] = _rotate(cc0, sc0, phic0, dphic)
        angles[8] -= 1.0
        while phi1 >= TWO_PI:
            phi1 -= TWO_PI
            angles[2] += 1.0
            angles[8] = 0.0
        while phic1 >= TWO_PI:
            phic1 -= TWO_PI
            angles[3] += 1.0
            angles[8] = 0.0
        angles[0] = phi1
        angles[1] = phic1
        # Each window phase by its own increment, wrapped to [0, period) on its own.
        for k in range(rows):
            period = d_p[k]
            r1 = phase[k] + h * (rate[k] + 0.5 * curv[k] * h)
            while r1 < 0.0:
                r1 += period
            while r1 >= period:       # also catches a tiny negative that rounded up to P
                r1 -= period
            phase[k] = r1
    return steps


@jit
def rhs_forces(y, phi, phic, w, alpha, p, nb, co, so, u_left, u_right):
    """Derivative and bearing forces at one instant (for equilibrium and tests)."""
    c = np.empty(nb)
    s = np.empty(nb)
    cph, sph, ww = _trig_at(0.0, phi, math.cos(phi), math.sin(phi), w, alpha, phic,
                            math.cos(phic), math.sin(phic), 0.0, 0.0, co, so, c, s, nb)
    dy = np.empty(12)
    force = np.empty(4)
    _rhs(y, c, s, u_left, u_right, cph, sph, ww, alpha, _scalars(p), nb, dy, force)
    return dy, force
