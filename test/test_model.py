"""The model's set-up numerics against theory: RK4's stability boundary in every
direction, rest states under every kind of load (found by its own Newton solver,
without scipy's), the mode that limits the step, and the stiffness a refusal
suggests.
"""

import cmath
import math
import subprocess
import sys

import numpy as np
import pytest

from bearing_sim_ros.physics.model import RotorBearingModel, rk4_stable_scale
from bearing_sim_ros.physics.params import ParameterError
from bearing_sim_ros.rig.session import Session

from conftest import paper_config


def amplification(z):
    return abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24)


@pytest.mark.parametrize("angle", np.linspace(0.5 * math.pi + 1e-3, 1.5 * math.pi - 1e-3, 25))
def test_rk4_scale_is_the_edge_of_the_stability_region_in_every_direction(angle):
    d = cmath.exp(1j * angle)
    s = rk4_stable_scale(d)
    assert 2.5 < s < 3.0
    assert amplification(s * d) <= 1 + 2e-12
    assert amplification((s + 1e-9) * d) > 1
    # Nothing closer in is unstable (the region is star-shaped about 0 along the ray).
    assert all(amplification(f * s * d) <= 1 + 2e-12 for f in np.linspace(0.01, 1, 200))


def test_rk4_scale_on_the_axes_and_for_growing_modes():
    assert rk4_stable_scale(1j) == pytest.approx(2 * math.sqrt(2), abs=1e-12)
    # On the negative real axis R(-s) = 1 again where 1 - s/2 + s^2/6 - s^3/24 = 0.
    root = max(r.real for r in np.roots([-1 / 24, 1 / 6, -1 / 2, 1]) if abs(r.imag) < 1e-9)
    assert rk4_stable_scale(-1.0) == pytest.approx(root, abs=1e-12)
    assert rk4_stable_scale(1.0) == 0.0           # a growing mode has no stable step
    assert rk4_stable_scale(cmath.exp(0.3j)) == 0.0


LOADS = {
    "paper": {},
    "side": {"rotor__external_load_x": 400.0},
    "down": {"rotor__external_load_y": -500.0},
    "up": {"rotor__external_load_y": 150.0},
    "heavy_left": {"rotor__bearing_mass_left": 40.0, "rotor__external_load_x": -250.0},
    "soft_shaft": {"rotor__shaft_stiffness": 2e6},
}


@pytest.mark.parametrize("name", sorted(LOADS))
def test_the_rest_state_balances_every_load(name):
    """The bearings carry the weight and the extra load between them (a symmetric rig
    evenly); no acceleration is left over."""
    cfg = paper_config(**LOADS[name], rotor__eccentricity=1e-5)
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = model.static_equilibrium(0.3)
    dy, force = model.derivative(y0, phic=0.3)
    r = cfg.rotor
    assert np.max(np.abs(dy)) < 1e-9 * r.gravity
    fx_l, fy_l, fx_r, fy_r = force
    weight = (r.bearing_mass_left + r.bearing_mass_right + r.disk_mass) * r.gravity
    assert fx_l + fx_r == pytest.approx(-r.external_load_x, abs=1e-6)
    assert fy_l + fy_r == pytest.approx(weight - r.external_load_y, rel=1e-9)
    if r.bearing_mass_left == r.bearing_mass_right:     # a symmetric rig shares it evenly
        assert fx_l == pytest.approx(fx_r, abs=1e-6)
        assert fy_l == pytest.approx(fy_r, rel=1e-9)
    assert model.params[6] == r.eccentricity      # the unbalance is put back afterwards


def test_rest_states_are_found_without_scipys_solver():
    """Newton with halving finds every one of them; the fallback (0.4 s to import) stays
    unloaded, so start-up stays fast."""
    code = (
        "import sys\n"
        "from conftest import paper_config\n"
        "from bearing_sim_ros.rig.session import Session\n"
        f"for overrides in {list(LOADS.values())!r}:\n"
        "    Session(paper_config(**overrides))\n"
        "print('scipy.optimize' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(__import__("pathlib").Path(__file__).parent))
    assert out.stdout.strip() == "False", out.stderr


@pytest.mark.parametrize("light,dof", [("left", "left bearing"), ("right", "right bearing")])
def test_the_step_limit_names_the_stiffest_mode_and_its_frequency(light, dof):
    cfg = paper_config(**{f"rotor__bearing_mass_{light}": 0.5})
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = model.static_equilibrium()
    limit = model.step_limit(y0)
    assert limit.dof.startswith(dof)
    top = model.linear_modes()[-1]                # undamped; damping moves it a little
    assert limit.frequency == pytest.approx(top, rel=0.02)
    # The limit is RK4's edge for that lightly damped mode: h |lambda| = s(direction),
    # between 2.79 (real axis) and 2.96, with |lambda| close to 2 pi f.
    assert 2.7 < limit.max_step * 2 * math.pi * limit.frequency < 3.0


def test_a_refused_contact_stiffness_suggests_one_that_works():
    cfg = {"bearing__contact_stiffness": 2e4, "rotor__bearing_mass_left": 20.0,
           "rotor__external_load_x": 300.0}
    with pytest.raises(ParameterError) as err:
        Session(paper_config(**cfg))
    text = str(err.value)
    assert "at rest the left bearing" in text
    need = float(text.split("needs >= ")[1].split()[0])
    Session(paper_config(**{**cfg, "bearing__contact_stiffness": need}))
    with pytest.raises(ParameterError, match="too soft to carry the static load"):
        Session(paper_config(**{**cfg, "bearing__contact_stiffness": need / 20}))


@pytest.mark.parametrize("side,axis", [(0.0, "disk y"), (3000.0, "disk x"),
                                       # a side load a third of the disk's weight (315 N):
                                       # the disk sits lower than it sits sideways
                                       (100.0, "disk y")])
def test_a_refused_shaft_stiffness_suggests_one_that_works(side, axis):
    cfg = {"rotor__shaft_stiffness": 1e4, "rotor__external_load_x": side}
    with pytest.raises(ParameterError) as err:
        Session(paper_config(**cfg))
    text = str(err.value)
    assert f"at rest the {axis} sits" in text
    need = float(text.split("needs >= ")[1].split()[0])
    Session(paper_config(**{**cfg, "rotor__shaft_stiffness": 1.05 * need}))
    with pytest.raises(ParameterError, match="too soft for the disk's load"):
        Session(paper_config(**{**cfg, "rotor__shaft_stiffness": 0.9 * need}))


def test_the_limiting_mode_is_named_by_its_damped_or_its_decay_frequency():
    """Heavy journal damping lowers the top mode's oscillation below its undamped
    frequency; heavier still it stops oscillating, and the stiffest 'mode' is the
    journal's own decay at c_b / m_b."""
    damped = paper_config(rotor__bearing_damping=2e4)
    model = RotorBearingModel(damped.rotor, damped.bearing)
    limit = model.step_limit(model.static_equilibrium())
    assert limit.frequency < 0.9 * model.linear_modes()[-1]
    over = paper_config(rotor__bearing_damping=1e6)
    model = RotorBearingModel(over.rotor, over.bearing)
    limit = model.step_limit(model.static_equilibrium())
    decay = 1e6 / over.rotor.bearing_mass_left / (2 * math.pi)
    assert limit.frequency == pytest.approx(decay, rel=0.01)
    # A real eigenvalue: RK4's edge on the negative real axis is 2.785.
    assert limit.max_step * 2 * math.pi * limit.frequency == pytest.approx(2.785, rel=0.01)


def test_a_loose_root_from_either_solver_is_polished_to_balance(monkeypatch):
    from bearing_sim_ros.physics import model as model_module

    cfg = paper_config(rotor__external_load_x=200.0)
    exact = RotorBearingModel(cfg.rotor, cfg.bearing).static_equilibrium()
    real = model_module._damped_newton

    def loose(residual, newton_step, q, **kw):
        root = real(residual, newton_step, q, **kw)
        return root * (1 + 1e-4)                 # off by 1e-4 of itself

    monkeypatch.setattr(model_module, "_damped_newton", loose)
    m = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = m.static_equilibrium()
    dy, _ = m.derivative(y0)
    assert np.max(np.abs(dy)) < 1e-9 * cfg.rotor.gravity
    assert y0 == pytest.approx(exact, rel=1e-9, abs=1e-15)


def test_the_suggested_contact_stiffness_lets_one_ball_carry_the_heaviest_bearing():
    """The suggestion: the stiffness at which a single ball would hold the heaviest
    bearing's load with the journal 1 mm (the model's range) from centre, rounded up
    (the load is bounded by adding the magnitudes of weight and extra load)."""
    cfg = {"rotor__bearing_mass_left": 20.0, "rotor__external_load_x": 300.0}
    with pytest.raises(ParameterError) as err:
        Session(paper_config(**cfg, bearing__contact_stiffness=2e4))
    need = float(str(err.value).split("needs >= ")[1].split()[0])
    stiff = paper_config(**cfg)
    model = RotorBearingModel(stiff.rotor, stiff.bearing)
    _, force = model.derivative(model.static_equilibrium())
    heaviest = max(math.hypot(force[0], force[1]), math.hypot(force[2], force[3]))
    one_ball = heaviest / (1e-3 - stiff.bearing.clearance) ** 1.5
    assert one_ball <= need < 1.5 * one_ball
    Session(paper_config(**cfg, bearing__contact_stiffness=need))


def test_where_newton_gives_up_scipys_solver_finds_the_same_rest_state(monkeypatch):
    from bearing_sim_ros.physics import model as model_module

    cfg = paper_config(rotor__external_load_x=150.0, rotor__bearing_mass_left=9.0)
    exact = RotorBearingModel(cfg.rotor, cfg.bearing).static_equilibrium()
    monkeypatch.setattr(model_module, "_damped_newton", lambda *a, **k: None)
    m = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = m.static_equilibrium()
    assert y0 == pytest.approx(exact, rel=1e-9, abs=1e-15)
    assert np.max(np.abs(m.derivative(y0)[0])) < 1e-9 * cfg.rotor.gravity


def test_a_rig_without_gravity_rests_on_its_external_load():
    cfg = paper_config(rotor__gravity=0.0, rotor__external_load_y=-400.0)
    session = Session(cfg)
    _, force = session.model.derivative(session.state)
    assert force[1] + force[3] == pytest.approx(400.0, rel=1e-9)


def test_a_refused_contact_stiffness_names_the_journal_furthest_out():
    with pytest.raises(ParameterError, match="at rest the right bearing y sits"):
        Session(paper_config(bearing__contact_stiffness=2e4, rotor__bearing_mass_right=30.0))


def test_the_shaft_suggestion_counts_a_vertical_load_too():
    cfg = {"rotor__shaft_stiffness": 1e4, "rotor__external_load_y": -2000.0}
    with pytest.raises(ParameterError) as err:
        Session(paper_config(**cfg))
    need = float(str(err.value).split("needs >= ")[1].split()[0])
    Session(paper_config(**{**cfg, "rotor__shaft_stiffness": 1.05 * need}))
    with pytest.raises(ParameterError, match="too soft for the disk's load"):
        Session(paper_config(**{**cfg, "rotor__shaft_stiffness": 0.9 * need}))


def test_an_undamped_rig_is_limited_by_its_top_mode():
    """Without damping every eigenvalue is imaginary up to rounding; none of them may be
    taken for an unstable mode and skipped (that once put the limit at the 597 Hz mode)."""
    cfg = paper_config(rotor__bearing_damping=0.0, rotor__disk_damping=0.0)
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    limit = model.step_limit(model.static_equilibrium())
    top = model.linear_modes()[-1]
    assert limit.frequency == pytest.approx(top, rel=1e-3)
    assert limit.max_step == pytest.approx(2 * math.sqrt(2) / (2 * math.pi * top), rel=1e-3)


def _jacobian_with(*blocks):
    """A 12 x 12 Jacobian of the given eigenvalues (reals, or (a, b) for a +- ib),
    the rest rigid (0); the first block sits on the right bearing's x."""
    jac = np.zeros((12, 12))
    i = 0
    for b in blocks:
        if isinstance(b, tuple):
            a, w = b
            jac[i:i + 2, i:i + 2] = [[a, -w], [w, a]]
            i += 2
        else:
            jac[i, i] = b
            i += 1
    return jac


@pytest.mark.parametrize("blocks,limit", [
    # A rigid mode (lambda = 0), first, sets no limit and stops nothing after it.
    ((0.0, -1.0), rk4_stable_scale(-1.0)),
    # A physically unstable mode (real part 0.1 of |lambda|) is not the step's to limit.
    ((-1.0, (0.5, 5.0)), rk4_stable_scale(-1.0)),
    # A real part of 1e-16 |lambda| is eig's rounding of an undamped mode: it limits.
    ((-1.0, (1e-12, 1e4)), rk4_stable_scale(1j) / 1e4),
])
def test_the_step_limit_skips_rigid_and_unstable_modes_only(monkeypatch, blocks, limit):
    cfg = paper_config()
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    monkeypatch.setattr(model, "jacobian", lambda y0, cage_angle=0.0: _jacobian_with(*blocks))
    got = model.step_limit(np.zeros(12))
    assert got.max_step == pytest.approx(limit, rel=1e-6)


@pytest.mark.parametrize("overrides,names", [
    ({"rotor__shaft_stiffness": 1e12}, "right bearing y and left bearing y"),
    ({"bearing__contact_stiffness": 1e16}, "right bearing y and left bearing y"),
    ({"rotor__bearing_mass_left": 0.5}, "left bearing y"),
])
def test_the_step_limit_does_not_depend_on_the_eigensolvers_order(monkeypatch, overrides,
                                                                   names):
    """A symmetric rotor's top mode moves both journals alike, and LAPACK's order of tied
    eigenvalues differs between CPUs: every order of the same eigenpairs names the same
    positions, and a symmetric mode names both journals."""
    cfg = paper_config(**overrides)
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = model.static_equilibrium()
    eig = np.linalg.eig
    lam, vec = eig(model.jacobian(y0))
    results = set()
    rng = np.random.default_rng(3)
    for order in (np.arange(lam.size), np.arange(lam.size)[::-1], rng.permutation(lam.size)):
        # The same eigenpairs in another order, each vector with another phase and its
        # last bits changed (LAPACK's choices too): what a second machine may return.
        phase = np.exp(1j * np.arange(lam.size))[order]
        bits = 1.0 + 1e-12 * rng.standard_normal(vec.shape)
        monkeypatch.setattr(np.linalg, "eig",
                            lambda a, o=order, p=phase, b=bits: (lam[o], vec[:, o] * p * b))
        limit = model.step_limit(y0)
        results.add((limit.dof, round(limit.frequency, 3), limit.max_step))
    assert len(results) == 1, results
    assert results.pop()[0] == names


def test_a_symmetric_rotor_too_soft_to_stand_names_both_journals():
    with pytest.raises(ParameterError, match="at rest the right bearing y and the left "
                                             "bearing y sit 0.225 m from centre"):
        Session(paper_config(bearing__contact_stiffness=1e3))
