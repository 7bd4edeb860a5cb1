"""The compiled kernel against an independent numpy/solve_ivp transcription."""

import functools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bearing_sim_ros.physics.defects import compression_drop, window_angle
from bearing_sim_ros.physics.reference import ReferenceModel

from bearing_sim_ros.rig.session import Session

from conftest import FS, paper_config, rel_rms, simulate

SPAN = 0.04  # s


def reference_run(cfg, y0, with_defect):
    f = cfg.fault
    b = cfg.bearing
    beta = window_angle("inner", f.diameter, f.angle_mode, b.pitch_diameter, b.ball_diameter,
                        b.contact_angle, b.inner_race_diameter) if with_defect else 0.0
    ref = ReferenceModel(cfg.rotor, b, cfg.speed.initial, beta,
                         compression_drop(f.diameter, f.depth, b.ball_diameter),
                         f.bearing, f.start_angle)
    t_eval = np.arange(int(SPAN * FS)) / FS
    edges = np.concatenate([[0.0], ref.switching_times(0.0, t_eval[-1]), [t_eval[-1]]])
    out = np.empty((t_eval.size, 12))
    y = y0.copy()
    for a, b_ in zip(edges[:-1], edges[1:]):
        # Integrate each window-free piece with the drop frozen at its midpoint; the
        # piece's end state starts the next one.
        u = ref.drops(0.5 * (a + b_))
        sel = (t_eval >= a) & (t_eval <= b_)
        times = t_eval[sel]
        grid = times if times.size and times[-1] == b_ else np.append(times, b_)
        sol = solve_ivp(lambda t, s: ref.rhs(t, s, u), (a, b_), y, method="DOP853",
                        rtol=1e-11, atol=1e-16, t_eval=grid, max_step=2e-5)
        out[sel] = sol.y[:, :times.size].T
        y = sol.y[:, -1]
    return out, edges.size - 2


PAIRS = {"right/displacement": (0, 1), "left/displacement": (4, 5),
         "disk/displacement": (2, 3), "right/velocity": (6, 7), "left/velocity": (10, 11)}


@functools.lru_cache(maxsize=None)
def reference_solution(with_defect):
    """The reference run from the rest state (the same whatever the kernel's step)."""
    cfg = paper_config(fault__type="inner" if with_defect else "none")
    y0 = Session(cfg).model.static_equilibrium(0.0)
    return reference_run(cfg, y0, with_defect)


def worst_error(with_defect, step_divisor):
    cfg = paper_config(fault__type="inner" if with_defect else "none")
    cfg = cfg.with_overrides({"sampling.max_step": cfg.sampling.max_step / step_divisor})
    session, data = simulate(cfg, SPAN, settle=0.0)
    ref, switches = reference_solution(with_defect)
    if with_defect:
        assert switches >= 2 * 8      # the span covers several defect passages
    return max(rel_rms(data[name][:, axis], ref[:, col])
               for name, cols in PAIRS.items() for axis, col in enumerate(cols))


@pytest.mark.parametrize("with_defect", [False, True], ids=["healthy", "inner"])
def test_kernel_matches_reference_and_converges_at_fourth_order(with_defect):
    default = worst_error(with_defect, 1)
    halved = worst_error(with_defect, 2)
    assert default < 1e-4                 # the design's accuracy bound, at the default step
    # RK4 toward an independent DOP853 solution: ~16x per halving (8x allows for the
    # reference's own 1e-7 floor).
    assert halved < default / 8


def test_reference_switching_times_are_every_change_of_its_drops():
    """Against a brute-force scan of drops(t): every entry or exit of a ball, no other."""
    cfg = paper_config(fault__type="inner")
    b = cfg.bearing
    beta = window_angle("inner", 5e-4, "geometric", b.pitch_diameter, b.ball_diameter,
                        b.contact_angle, b.inner_race_diameter)
    for start in (0.0, 1.3, 4.0):
        ref = ReferenceModel(cfg.rotor, b, 300.0, beta, 5e-6, "right", start)
        for t0, t1 in ((0.0137, 0.0619), (-0.05, 0.01), (-0.05, -0.01)):
            times = ref.switching_times(t0, t1)
            grid = np.linspace(t0, t1, 200001)
            state = ref.drops(grid[:, None])             # (n, balls)
            changes = np.flatnonzero(np.any(state[1:] != state[:-1], axis=1))
            assert times.size == changes.size > 10
            assert np.all((grid[changes] <= times) & (times <= grid[changes + 1]))


def test_reference_rhs_uses_the_drops_at_t_unless_given_others():
    cfg = paper_config(fault__type="inner")
    ref = ReferenceModel(cfg.rotor, cfg.bearing, 300.0, 0.3, 5e-6, "right", 0.0)
    y = np.zeros(12)
    y[1] = y[5] = -2e-5                         # journals pressed into the bottom balls
    def loaded_in_window(t):            # a ball over the defect, low enough to touch
        theta = ref.wc * t + ref.offsets
        return np.any((ref.drops(t) > 0) & (np.sin(theta) < -0.5))

    t = next(t for t in np.linspace(0, 0.05, 50001) if loaded_in_window(t))
    assert np.array_equal(ref.rhs(t, y), ref.rhs(t, y, u_override=ref.drops(t)))
    assert not np.array_equal(ref.rhs(t, y), ref.rhs(t, y, u_override=np.zeros(8)))
