"""A preloaded bearing (negative ``bearing.clearance``): every ball compressed at rest.

An interference fit takes up a deep-groove bearing's clearance and can leave it
preloaded; CWRU's inner-race records strike all round the revolution, which a
bearing with clearance under a radial load cannot do (docs/sim-to-real.md, F5).
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.physics.defects import Defect, load_zone_fraction
from bearing_sim_ros.physics.model import RotorBearingModel
from bearing_sim_ros.rig.config import ConfigError, load_config

from conftest import ROOT

PRESET = ROOT / "config" / "cwru_6205_de_12k.yaml"


@pytest.mark.parametrize("clearance, loaded", [(5e-6, None), (-5e-6, 9)])
def test_every_ball_is_compressed_at_rest_when_preloaded(clearance, loaded):
    cfg = load_config(PRESET, {"bearing.clearance": clearance})
    model = RotorBearingModel(cfg.rotor, cfg.bearing)
    y = model.static_equilibrium()
    b = cfg.bearing
    theta = 2 * math.pi * np.arange(b.ball_count) / b.ball_count
    for x, yy in ((y[0], y[1]), (y[4], y[5])):          # the right and left journals
        delta = x * np.cos(theta) + yy * np.sin(theta) - clearance
        n = int(np.sum(delta > 0))
        if loaded is None:
            assert n < b.ball_count                      # a load zone: some balls free
        else:
            assert n == loaded                           # all round
        # The balls carry the journal's load: the resultant points down.
        f = np.where(delta > 0, b.contact_stiffness * np.maximum(delta, 0) ** 1.5, 0.0)
        assert np.sum(f * np.sin(theta)) < 0


def test_a_defect_is_loaded_all_round_when_preloaded():
    inner = Defect("inner", "right", 5e-4, 1e-3)
    top = Defect("outer", "right", 5e-4, 1e-3, start_angle=math.pi / 2)
    # The journal sits 1 um below centre: under 5 um of preload no ball comes free.
    assert load_zone_fraction(inner, 0.0, -1e-6, -5e-6) == 1.0
    assert load_zone_fraction(top, 0.0, -1e-6, -5e-6) == 1.0
    # With clearance, the same journal leaves the top free and the inner defect in a zone.
    assert load_zone_fraction(top, 0.0, -1e-5, 5e-6) == 0.0
    assert 0.0 < load_zone_fraction(inner, 0.0, -1e-5, 5e-6) < 0.5


def test_a_preload_beyond_the_range_is_refused_with_the_key():
    with pytest.raises(ConfigError, match=r"bearing.clearance = -3e-05.*>= -2e-05"):
        load_config(PRESET, {"bearing.clearance": -3e-5})
