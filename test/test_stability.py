"""The step-stability check at load time predicts where RK4 really goes unstable."""

import re

import numpy as np
import pytest

from bearing_sim_ros.physics import kernel
from bearing_sim_ros.physics.model import RotorBearingModel, rk4_stable_scale
from bearing_sim_ros.physics.params import ParameterError
from bearing_sim_ros.rig.session import Session

from conftest import paper_config

STIFF = dict(rotor__shaft_stiffness=1e12, fault__type="none", rotor__eccentricity=0.0)


def stiff_limit():
    cfg = paper_config(**STIFF)
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    return model.step_limit(model.static_equilibrium())


def run_kernel(session, h_max, samples=2400):
    """Step a session's rest state with ``h_max`` (s), bypassing the check; max |x| (m)."""
    n = samples
    w = np.zeros(n)
    t = session._table
    y = session.state.copy()
    kernel.advance(y, kernel.fresh_angles(), session._phase.copy(), float(session.sim_rate), w,
                   np.zeros(n), w, np.zeros(n), session.model.params, session.model.ball_count,
                   session.model.ball_cos, session.model.ball_sin, *t.columns, h_max,
                   np.empty((n, kernel.N_OUT)), session._no_balls,
                   session._no_hits, session._no_depths)
    return float(np.max(np.abs(y[:6]))) if np.all(np.isfinite(y)) else np.inf


def test_rk4_region_on_the_axes():
    assert rk4_stable_scale(1j) == pytest.approx(2 * np.sqrt(2), abs=1e-6)
    assert rk4_stable_scale(-1.0) == pytest.approx(2.7852935, abs=1e-5)


def test_the_predicted_limit_separates_stable_from_unstable_steps():
    limit = stiff_limit()
    assert limit.frequency == pytest.approx(88945, rel=1e-3)
    session = Session(paper_config(**STIFF, sampling__max_step=0.9 * limit.max_step))
    rest = float(np.max(np.abs(session.state[:6])))
    # 50 ms at rest: just below the limit the rest state holds...
    assert run_kernel(session, 0.98 * limit.max_step) == pytest.approx(rest, rel=1e-6)
    # ...just above it round-off grows without bound.
    assert run_kernel(session, 1.03 * limit.max_step) > 1e-3


def test_a_config_beyond_the_limit_is_refused_with_the_step_it_needs():
    limit = stiff_limit()
    with pytest.raises(ParameterError) as err:
        Session(paper_config(**STIFF))
    text = str(err.value)
    assert text.startswith("sampling.max_step = 2.1e-05:")
    assert "8.894e+04 Hz" in text and f"{limit.max_step:.3g} s" in text
    Session(paper_config(**STIFF, sampling__max_step=0.99 * limit.max_step))   # accepted


@pytest.mark.parametrize("key,value,needs", [
    ("bearing.contact_stiffness", 1e3, "N/m^1.5"),
    ("rotor.shaft_stiffness", 1e3, "N/m"),
])
def test_a_rest_position_out_of_range_is_refused(key, value, needs):
    pattern = rf"^{re.escape(key)} = {value!r}: too soft.*needs >= \S+ {re.escape(needs)} "
    with pytest.raises(ParameterError, match=pattern):
        Session(paper_config(**{key.replace(".", "__"): value}))


def test_the_paper_case_has_ample_margin():
    cfg = paper_config()
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    limit = model.step_limit(model.static_equilibrium())
    # The top linear mode (792 Hz undamped, model.md; 791.9 Hz with its damping)
    # sets a limit far above one sample.
    assert limit.frequency == pytest.approx(792.15, abs=0.5)
    assert limit.max_step > 20 / cfg.sampling.rate


def test_no_static_equilibrium_is_one_clear_error(monkeypatch):
    """Where no rest state exists (here accelerations no position can cancel), say so."""
    cfg = paper_config()
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    real = model.derivative

    def unbalanced(y, *args, **kwargs):
        dy, force = real(y, *args, **kwargs)
        dy[6:12] = 1.0 + 1e12 * np.asarray(y[:6]) ** 2     # >= 1 m/s^2 everywhere
        return dy, force

    monkeypatch.setattr(model, "derivative", unbalanced)
    with pytest.raises(ParameterError, match="no static equilibrium found"):
        model.static_equilibrium()


def test_damped_newton_finds_the_rest_state_of_stiff_contacts():
    """Where scipy's hybrid solver gave up (1e16 N/m^1.5), Newton with halving converges."""
    cfg = paper_config(bearing__contact_stiffness=1e16)
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    y0 = model.static_equilibrium()
    dy, force = model.derivative(y0)
    assert np.max(np.abs(dy[6:12])) < 1e-6
    load = (cfg.rotor.bearing_mass_right + 0.5 * cfg.rotor.disk_mass) * cfg.rotor.gravity
    assert force[3] == pytest.approx(load, rel=1e-6)
