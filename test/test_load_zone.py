"""Defects outside the load zone are reported, and a type change to outer lands in it."""

import math
import subprocess
import sys

import numpy as np
import pytest

from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.io.messages import MessageStream
from bearing_sim_ros.rig.session import Session

from conftest import FS, paper_config, rel_rms, simulate
from timing import bound


def truth_values(session, index=1):
    msg = MessageStream(session.config).ground_truth_message(session.ground_truth())
    return {v["key"]: v["value"] for v in msg.fields["status"][index]["values"]}


def test_an_outer_defect_at_three_o_clock_is_flagged_and_makes_no_impacts():
    cfg = paper_config(fault__type="outer", fault__start_angle=0.0)
    assert cfg.fault.start_angle == 0.0           # given explicitly: kept
    session, data = simulate(cfg, 1.3)
    assert session.faults[0].load_fraction == 0.0 and not session.faults[0].loaded
    (warning,) = session.unloaded_faults()
    assert "fault.start_angle = 0 rad" in warning and "4.7124 rad (270 deg)" in warning
    values = truth_values(session)
    assert values["loaded"] == "False" and values["load_zone_fraction"] == "0.0"
    # The claim is physical: a ball there carries no load, so losing compression
    # changes nothing. The run is the healthy rig's up to the round-off of the
    # steps the kernel still splits at the window's edges.
    _, healthy = simulate(paper_config(fault__type="none"), 1.3)
    assert rel_rms(data["right/accel"], healthy["right/accel"]) < 1e-6


def test_load_zone_share_of_a_turning_defect_follows_the_rest_position():
    session = Session(paper_config())
    x, y = session.state[0:2]
    gamma = session.config.bearing.clearance
    # The arc where x cos + y sin > gamma, over 2 pi, counted on a fine grid.
    theta = np.linspace(0, 2 * np.pi, 200001)[:-1]
    share = np.mean(x * np.cos(theta) + y * np.sin(theta) > gamma)
    assert session.faults[0].load_fraction == pytest.approx(share, abs=1e-4)
    assert 0.3 < share < 0.35                       # about +-60 deg around 6 o'clock
    assert session.unloaded_faults() == []
    assert truth_values(session)["loaded"] == "True"


def test_changing_only_the_type_to_outer_places_the_defect_in_the_load_zone():
    cfg = paper_config(fault__type="outer")         # the paper file says start_angle 0
    assert cfg.fault.start_angle == pytest.approx(3 * math.pi / 2)
    session, data = simulate(cfg, 1.3)
    assert session.faults[0].loaded and session.unloaded_faults() == []
    spec = analysis.envelope_spectrum(data["right/accel"][:, 1], FS)
    assert analysis.line_snr(spec, session.ground_truth().frequencies.bpfo) >= 20
    # Inner and ball defects keep their angle: for them it is only a phase.
    assert paper_config(fault__type="ball").fault.start_angle == 0.0
    # Also through Config.with_overrides, the path datasets and the rig take.
    assert paper_config().with_overrides({"fault.type": "outer"}).fault.start_angle == \
        pytest.approx(3 * math.pi / 2)


def test_physics_params_and_defects_import_without_a_cycle():
    """Each module imports on its own first, and neither imports the other lazily."""
    for first in ("defects", "params"):
        code = (f"import sys, bearing_sim_ros.physics.{first} as m; "
                "print('bearing_sim_ros.physics.params' in sys.modules)")
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=bound(120))
        assert res.returncode == 0, res.stderr
    res = subprocess.run([sys.executable, "-c", "import sys, bearing_sim_ros.physics.defects; "
                          "print('bearing_sim_ros.physics.params' in sys.modules)"],
                         capture_output=True, text=True, timeout=bound(120))
    assert res.stdout.strip() == "False"             # defects needs only names
    from pathlib import Path
    import bearing_sim_ros.physics.params as params
    source = Path(params.__file__).read_text()
    assert "    from .defects" not in source and "    import" not in source.split('"""', 2)[2]
