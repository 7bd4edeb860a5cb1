"""Installations: one seed, one installation, drawn within the documented ranges."""

import math

import numpy as np
import pytest

from bearing_sim_ros.config import load_config
from bearing_sim_ros.datasets.design import DesignError, loads_design
from bearing_sim_ros.physics.installation import Installation
from bearing_sim_ros.simulation import Session, concatenate

from conftest import ROOT

REALISTIC = ROOT / "config" / "cwru_realistic_12k.yaml"


def test_a_seed_is_one_installation_and_none_changes_nothing():
    base = load_config(REALISTIC)
    one, again = (Installation(base.with_overrides({"installation.seed": 5})) for _ in range(2))
    cfg = base.with_overrides({"installation.seed": 5})
    assert one.apply(cfg) == again.apply(cfg)
    other = base.with_overrides({"installation.seed": 6})
    assert Installation(other).apply(other).path != one.apply(cfg).path
    none = base.with_overrides({"installation.seed": -1})
    assert Installation(none).apply(none) is none
    alike = base.with_overrides({"installation.seed": 5, "installation.variability": 0.0})
    drawn = Installation(alike).apply(alike)
    assert (drawn.path, drawn.background, drawn.sensor) == (alike.path, alike.background,
                                                            alike.sensor)


def test_every_draw_lies_in_its_documented_range():
    base = load_config(REALISTIC, {"fault.type": "ball"})
    lo, hi = {}, {}
    for seed in range(300):
        cfg = base.with_overrides({"installation.seed": seed})
        f = Installation(cfg).factors
        got = Installation(cfg).apply(cfg)
        values = {
            "far": got.path.far_side_gain / base.path.far_side_gain,
            "modef": np.array([getattr(got.path, f"mode{k}_frequency") /
                               getattr(base.path, f"mode{k}_frequency") for k in (1, 2, 3)]),
            "modeg": np.array([getattr(got.path, f"mode{k}_gain") /
                               getattr(base.path, f"mode{k}_gain") for k in (1, 2, 3)]),
            "unbalance": got.background.unbalance_level / base.background.unbalance_level,
            "impacts": got.background.impact_rate / base.background.impact_rate,
            "mount": got.sensor.mount_frequency / base.sensor.mount_frequency,
            "offset": got.fault.ball_track_offset - base.fault.ball_track_offset,
            "looseness": got.background.looseness_level / base.background.looseness_level,
            "sub": got.background.looseness_subharmonic / base.background.looseness_subharmonic,
        }
        assert values["looseness"] == pytest.approx(3 * f["looseness_severity"] ** 2)
        assert values["sub"] == pytest.approx(max(0.0, (f["looseness_severity"] - 0.7) / 0.3))
        for k, v in values.items():
            lo[k] = min(lo.get(k, math.inf), float(np.min(v)))
            hi[k] = max(hi.get(k, -math.inf), float(np.max(v)))
    ranges = {"far": (2 ** -0.5, 2 ** 0.5), "modef": (0.85, 1.15), "modeg": (2 ** -0.5, 2 ** 0.5),
              "unbalance": (0.5, 2.0), "impacts": (0.25, 4.0), "mount": (0.75, 1.25),
              "offset": (0.0, 0.3), "looseness": (0.0, 3.0), "sub": (0.0, 1.0)}
    for k, (a, b) in ranges.items():
        assert a - 1e-12 <= lo[k] and hi[k] <= b + 1e-12, (k, lo[k], hi[k])
        # 300 draws reach into both ends of every range.
        assert lo[k] < a + 0.1 * (b - a) and hi[k] > b - 0.1 * (b - a), (k, lo[k], hi[k])


def test_a_session_runs_its_installation_and_regenerates_it():
    cfg = load_config(REALISTIC, {"installation.seed": 7})
    a, b = Session(cfg), Session(cfg)
    assert a.base_config == cfg and a.config != cfg
    assert a.config == Installation(cfg).apply(cfg)
    x, y = concatenate(a.run(0.2)), concatenate(b.run(0.2))
    assert all(np.array_equal(x[k], y[k]) for k in x)


DESIGN = """
base: {base}
duration: 0.05
grid:
  fault.type: [none, inner]
  installation.seed: [1, 2, 3, 4, 5]
split: {split}
"""


def test_a_dataset_never_puts_one_installation_in_two_splits(tmp_path):
    base = str(REALISTIC)
    design = loads_design(DESIGN.format(base=base, split="{fractions: {train: 0.6, test: 0.4}}"),
                          tmp_path / "d.yaml")
    by_installation = {}
    for run in design.runs:
        by_installation.setdefault(run.overrides["installation.seed"], set()).add(run.split)
    assert all(len(s) == 1 for s in by_installation.values())
    assert {s for v in by_installation.values() for s in v} == {"train", "test"}
    # Drawn per run: wide enough, each run its own; drawn from a short list, refused.
    wide = ("base: {b}\nduration: 0.05\nrepeats: 8\ngrid: {{fault.type: [none, inner]}}\n"
            "random: {{installation.seed: {{integers: [0, 1000000000]}}}}\n"
            "split: {{fractions: {{train: 0.5, test: 0.5}}}}\n").format(b=base)
    seeds = [r.overrides["installation.seed"] for r in loads_design(wide, tmp_path / "w").runs]
    assert len(set(seeds)) == len(seeds) == 16
    narrow = wide.replace("integers: [0, 1000000000]", "choice: [1, 2]")
    with pytest.raises(DesignError, match="installation.seed: installation [12] is in split"):
        loads_design(narrow, tmp_path / "n.yaml")
