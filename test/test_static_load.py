"""Static load: each bearing carries its journal plus half the disk (e = 0, no defect)."""

import numpy as np
import pytest

from bearing_sim_ros.physics.model import RotorBearingModel
from bearing_sim_ros.rig.session import Session

from conftest import paper_config


def expected_loads(cfg):
    r = cfg.rotor
    return ((r.bearing_mass_left + r.disk_mass / 2) * r.gravity,
            (r.bearing_mass_right + r.disk_mass / 2) * r.gravity)


def test_equilibrium_solver_balances_weight():
    cfg = paper_config(rotor__eccentricity=0.0, fault__type="none")
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    for cage in (0.0, 0.2, np.pi / 8):
        y = model.static_equilibrium(cage)
        dy, force = model.derivative(y, phic=cage)
        assert np.max(np.abs(dy[6:])) < 1e-9
        left, right = expected_loads(cfg)
        assert force[1] == pytest.approx(left, rel=1e-6)
        assert force[3] == pytest.approx(right, rel=1e-6)
        assert abs(force[0]) < 1e-6 * left and abs(force[2]) < 1e-6 * right


def test_simulated_rig_settles_to_static_load():
    """Released from the unloaded position at rest, the rig rings down to the static load."""
    cfg = paper_config(rotor__eccentricity=0.0, fault__type="none", speed__initial=0.0)
    session = Session(cfg)
    session.state[:] = 0.0          # journals centred, clearance open: a 10 um drop
    for _ in session.run(1.5):
        pass
    block = session.advance(480)
    left, right = expected_loads(cfg)
    assert np.mean(block["left/force"][:, 1]) == pytest.approx(left, rel=1e-6)
    assert np.mean(block["right/force"][:, 1]) == pytest.approx(right, rel=1e-6)
    assert np.max(np.abs(block["right/force"][:, 0])) < 1e-6 * right


def test_linear_modes_match_model_md():
    cfg = paper_config()
    modes = RotorBearingModel(cfg.rotor, cfg.bearing).linear_modes()
    assert modes == pytest.approx([141, 170, 580, 597, 785, 792], abs=1.0)
