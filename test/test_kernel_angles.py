"""The kernel's carried cosines and sines of the shaft and cage angles.

Each sample rotates them by its own increment instead of calling libm; they are
anchored again from libm whenever an angle wraps and at least every
``ANCHOR_SAMPLES`` samples. Checked here against libm at every sample start, at
speeds from a crawl (no wrap for minutes) to fast, with ramps, and against a
kernel that is never let to carry them.
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics import kernel
from bearing_sim_ros.rig.session import Session

from conftest import paper_config

OUT = kernel.OUT

#: How far the carried values may drift from libm's between two anchors (1): each
#: sample's stored angle rounds by half an ulp of 2 pi at most, and each rotation by a
#: few ulps of 1, over ``ANCHOR_SAMPLES`` samples at most.
DRIFT = kernel.ANCHOR_SAMPLES * (np.spacing(2 * np.pi) / 2 + 4 * np.finfo(float).eps)


def step(session, w, acc, angles, state=None, phase=None):
    """``session``'s kernel over the speeds ``w`` (rad/s) and accelerations ``acc``
    (rad/s^2) per simulated sample, from ``angles`` (and ``state`` and the defects'
    ``phase``, if given: all three carried on in place); the sample rows."""
    n = w.size
    out = np.empty((n, kernel.N_OUT))
    kernel.advance(session.state.copy() if state is None else state, angles,
                   session._phase.copy() if phase is None else phase,
                   float(session.sim_rate), w, acc,
                   w * session._cage_ratio, acc * session._cage_ratio, session.model.params,
                   session.model.ball_count, session.model.ball_cos, session.model.ball_sin,
                   *session._table.columns, session.config.sampling.max_step, out,
                   session._no_balls, session._no_hits, session._no_depths)
    return out


def ramp(w0, w1, n, fs):
    """Speeds at each sample start (rad/s) of a linear ramp from w0 to w1 over n samples,
    and its constant acceleration per sample."""
    acc = np.full(n, (w1 - w0) * fs / n)
    return w0 + acc / fs * np.arange(n), acc


@pytest.mark.parametrize("w0,w1", [(0.0, 0.0), (1e-3, 1e-3), (0.3, 2.0), (150.0, 150.0),
                                   (30.0, 600.0), (600.0, 20.0)])
def test_the_carried_cosines_and_sines_are_libm_s_at_every_sample_start(w0, w1):
    """At every sample start the rows' cos/sin of the cage angle are libm's of the row's
    angle to within ``DRIFT`` (some 9e-14); the shaft's at every block end (the rows give
    the shaft angle only unwrapped, with the turns' rounding in it)."""
    session = Session(paper_config(fault__type="outer"))
    fs = float(session.sim_rate)
    angles = kernel.fresh_angles()
    angles[0], angles[1] = 0.7, 5.9              # not at 0: the first anchor does the work
    n = 48000                                      # 1 s
    w, acc = ramp(w0, w1, n, fs)
    worst_cage = worst_shaft = 0.0
    rng = np.random.default_rng(5)
    start = 0
    while start < n:                               # uneven blocks: every size from 1 to 500
        m = min(n - start, int(rng.integers(1, 500)))
        out = step(session, w[start:start + m], acc[start:start + m], angles)
        worst_cage = max(worst_cage,
                         np.max(np.abs(out[:, OUT["cage_cos"]] - np.cos(out[:, OUT["cage_angle"]]))),
                         np.max(np.abs(out[:, OUT["cage_sin"]] - np.sin(out[:, OUT["cage_angle"]]))))
        worst_shaft = max(worst_shaft, abs(angles[4] - math.cos(angles[0])),
                          abs(angles[5] - math.sin(angles[0])))
        assert 0.0 <= angles[0] < 2 * math.pi and 0.0 <= angles[1] < 2 * math.pi
        assert angles[4] ** 2 + angles[5] ** 2 == pytest.approx(1.0, abs=2 * DRIFT)
        start += m
    assert worst_cage <= DRIFT and worst_shaft <= DRIFT, (worst_cage, worst_shaft)


def test_an_angle_that_wraps_is_anchored_again_from_libm_at_once():
    """The sample after a wrap starts from libm's values of the wrapped angle, exactly."""
    session = Session(paper_config(fault__type="none"))
    fs = float(session.sim_rate)
    angles = kernel.fresh_angles()
    angles[0] = 2 * math.pi - 1e-3                 # wraps within the first samples
    w = np.full(40, 200.0)
    out = step(session, w, np.zeros(40), angles)
    wrapped = np.flatnonzero(np.diff(out[:, OUT["shaft_angle"]] % (2 * math.pi)) < 0)[0] + 1
    phi = out[wrapped, OUT["shaft_angle"]] - 2 * math.pi   # one turn: exact to the ulp
    assert out[wrapped, OUT["shaft_cos"]] == pytest.approx(math.cos(phi), abs=1e-15)
    # After the run: the anchor countdown is full again less the samples since the wrap.
    assert angles[8] == kernel.ANCHOR_SAMPLES - (40 - wrapped)
    assert 0 < wrapped < 40 and fs == 48000.0


def drift(angles):
    return max(abs(angles[4] - math.cos(angles[0])), abs(angles[5] - math.sin(angles[0])),
               abs(angles[6] - math.cos(angles[1])), abs(angles[7] - math.sin(angles[1])))


def test_at_a_crawl_the_count_anchors_them_every_anchor_samples():
    """At 1e-4 rad/s nothing wraps for 17 hours: the countdown is what anchors them. Its
    count at each block end is the samples since the last of those anchors, and the
    values stay within ``DRIFT`` of libm's; a state whose countdown never runs out drifts
    ten times as far in 20,000 samples (the anchor is what holds them)."""
    session = Session(paper_config(fault__type="none"))
    anchor = int(kernel.ANCHOR_SAMPLES)
    angles = kernel.fresh_angles()
    angles[:2] = 1.0, 2.0
    total = 0
    for m in (1, 10, anchor - 11, anchor, anchor + 1, 1000, 3, 18735):
        step(session, np.full(m, 1e-4), np.zeros(m), angles)
        total += m
        since = (total - 1) % anchor
        assert angles[8] == anchor - 1 - since, (m, total)
        assert drift(angles) <= DRIFT
    unanchored = kernel.fresh_angles()
    unanchored[:2] = 1.0, 2.0
    step(session, np.full(1, 1e-4), np.zeros(1), unanchored)
    unanchored[8] = 1e18
    step(session, np.full(total - 1, 1e-4), np.zeros(total - 1), unanchored)
    assert unanchored[0] == angles[0] and drift(unanchored) > 10 * DRIFT


def test_the_same_run_with_every_sample_anchored_differs_only_by_rounding():
    """Against a run anchored at every sample start (libm four times a sample, as the kernel
    did before), over a fast ramp with an inner-race defect: the states differ by rounding
    the contact dynamics amplify (1e-13 of the journal's travel or less over 0.2 s)."""
    session = Session(paper_config(fault__type="inner"))
    fs = float(session.sim_rate)
    n = 9600
    w, acc = ramp(100.0, 300.0, n, fs)
    carried, anchored = kernel.fresh_angles(), kernel.fresh_angles()
    y_c, y_a = session.state.copy(), session.state.copy()
    p_c, p_a = session._phase.copy(), session._phase.copy()
    rows_c = step(session, w, acc, carried, y_c, p_c)
    rows_a = []
    for j in range(n):
        anchored[8] = 0.0                              # libm at this sample's start
        rows_a.append(step(session, w[j:j + 1], acc[j:j + 1], anchored, y_a, p_a))
    rows_a = np.concatenate(rows_a)
    assert not np.array_equal(rows_c, rows_a)         # the carried values are not libm's...
    for col in ("x_right", "y_right", "x_left", "y_left", "ax_right", "fy_left", "fx_right"):
        a, b = rows_c[:, OUT[col]], rows_a[:, OUT[col]]
        assert np.max(np.abs(a - b)) <= 1e-11 * np.max(np.abs(b)), col   # ...nearly
    assert np.array_equal(rows_c[:, OUT["shaft_angle"]], rows_a[:, OUT["shaft_angle"]])


def test_an_angle_state_of_the_old_size_is_refused():
    session = Session(paper_config())
    with pytest.raises(ValueError, match="N_ANGLES"):
        step(session, np.full(4, 10.0), np.zeros(4), np.zeros(4))
