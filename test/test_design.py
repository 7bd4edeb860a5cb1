"""Dataset designs expanded into runs, without running any: what each run draws,
how splits are cut, what identifies a run's file, and every refusal.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.datasets.design import MAX_RUNS, DesignError, loads_design

from conftest import ROOT

BASE = f"base: {ROOT}/config/paper_jis6306.yaml\n"
HERE = ROOT / "test" / "design.yaml"        # anchors relative paths; never written


def design(text, path=HERE):
    return loads_design(BASE + text, path)


def test_the_grid_is_every_combination_in_order_times_the_repeats():
    d = design("duration: 0.1\nrepeats: 3\ngrid:\n  fault.type: [inner, outer]\n"
               "  speed.initial: [100.0, 200.0, 300.0]\n")
    assert len(d.runs) == 18 and d.grid_keys == ("fault.type", "speed.initial")
    assert [r.run_id for r in d.runs] == [f"{i:05d}" for i in range(18)]
    assert [r.index for r in d.runs] == list(range(18))
    expected = [(f, s, r) for f in ("inner", "outer") for s in (100.0, 200.0, 300.0)
                for r in range(3)]
    assert [(r.overrides["fault.type"], r.overrides["speed.initial"], r.repeat)
            for r in d.runs] == expected
    assert all(r.duration == 0.1 and r.fmt == "npz" and r.file == f"runs/{r.run_id}.npz"
               for r in d.runs)
    assert d.simulated_seconds == pytest.approx(1.8)
    assert all(r.split == "train" for r in d.runs)       # no split rule: all train


def test_no_grid_is_one_condition():
    d = design("duration: 0.5\nrepeats: 4\nformat: mat\nchannels: [right/accel]\n")
    assert len(d.runs) == 4 and all(r.condition == {} for r in d.runs)
    assert all(r.channels == ("right/accel",) and r.file.endswith(".mat") for r in d.runs)


def test_random_factors_follow_their_distributions_and_stay_in_range():
    d = design("duration: 0.1\nrepeats: 1000\nseed: 5\nrandom:\n"
               "  sensor.noise_stddev: {uniform: [0.5, 1.5]}\n"
               "  fault.diameter: {loguniform: [1.0e-4, 1.0e-3]}\n"
               "  fault.type: {choice: [inner, outer, ball]}\n")
    assert d.random_keys == ("fault.diameter", "fault.type", "sensor.noise_stddev")
    noise = np.array([r.overrides["sensor.noise_stddev"] for r in d.runs])
    size = np.array([r.overrides["fault.diameter"] for r in d.runs])
    kinds = [r.overrides["fault.type"] for r in d.runs]
    assert noise.min() >= 0.5 and noise.max() < 1.5
    assert noise.mean() == pytest.approx(1.0, abs=0.03)
    assert noise.std() == pytest.approx(1 / math.sqrt(12), rel=0.06)
    assert size.min() >= 1e-4 and size.max() < 1e-3
    logs = np.log10(size)                      # uniform in the exponent
    assert logs.mean() == pytest.approx(-3.5, abs=0.03)
    assert logs.std() == pytest.approx(1 / math.sqrt(12), rel=0.06)
    for kind in ("inner", "outer", "ball"):
        assert kinds.count(kind) == pytest.approx(1000 / 3, rel=0.12)


def test_every_run_gets_its_own_sensor_seed_unless_the_design_sets_one():
    d = design("duration: 0.1\nrepeats: 50\n")
    seeds = [r.overrides["sensor.seed"] for r in d.runs]
    assert len(set(seeds)) == 50 and all(0 <= s < 2**62 for s in seeds)
    fixed = design("duration: 0.1\nrepeats: 3\ngrid: {sensor.seed: [7]}\n")
    assert [r.overrides["sensor.seed"] for r in fixed.runs] == [7, 7, 7]
    drawn = design("duration: 0.1\nrepeats: 3\nrandom: {sensor.seed: {choice: [1, 2]}}\n")
    assert {r.overrides["sensor.seed"] for r in drawn.runs} <= {1, 2}


def test_what_a_run_draws_depends_on_the_design_seed_its_condition_and_its_repeat():
    text = "duration: 0.1\nrepeats: 3\nrandom: {rotor.eccentricity: {uniform: [0, 1.0e-5]}}\n"
    a = design("seed: 1\n" + text)
    assert [r.overrides for r in a.runs] == [r.overrides for r in design("seed: 1\n" + text).runs]
    b = design("seed: 2\n" + text)
    assert all(x.overrides != y.overrides for x, y in zip(a.runs, b.runs))
    assert len({json.dumps(r.overrides) for r in a.runs}) == 3


def test_fractions_cut_the_conditions_by_largest_remainder():
    d = design("duration: 0.1\nrepeats: 2\nseed: 11\ngrid: {speed.initial: [10, 20, 30, 40, "
               "50, 60, 70, 80]}\nsplit: {fractions: {train: 0.7, val: 0.15, test: 0.15}}\n")
    per_condition = {}
    for r in d.runs:
        per_condition.setdefault(r.condition["speed.initial"], set()).add(r.split)
    assert all(len(s) == 1 for s in per_condition.values())
    counts = [list(per_condition.values()).count({name}) for name in ("train", "val", "test")]
    assert counts == [6, 1, 1]
    other = design("duration: 0.1\nrepeats: 2\nseed: 12\ngrid: {speed.initial: [10, 20, 30, "
                   "40, 50, 60, 70, 80]}\nsplit: {fractions: {train: 0.7, val: 0.15, "
                   "test: 0.15}}\n")
    assert [r.split for r in other.runs] != [r.split for r in d.runs]   # the seed shuffles
    half = design("duration: 0.1\ngrid: {speed.initial: [10, 20, 30]}\n"
                  "split: {fractions: {train: 0.5, test: 0.5}}\n")
    assert sorted(r.split for r in half.runs) in (["test", "train", "train"],
                                                   ["test", "test", "train"])


def test_a_split_by_a_grid_key_puts_the_named_values_in_test_and_val():
    d = design("duration: 0.1\ngrid: {speed.initial: [10, 20, 30]}\n"
               "split: {by: speed.initial, test: [30], val: [10]}\n")
    assert {r.overrides["speed.initial"]: r.split for r in d.runs} == {
        10: "val", 20: "train", 30: "test"}
    only_test = design("duration: 0.1\ngrid: {speed.initial: [10, 20]}\n"
                       "split: {by: speed.initial, test: [20]}\n")
    assert [r.split for r in only_test.runs] == ["train", "test"]


def test_a_run_is_identified_by_everything_that_makes_its_file():
    base = design("duration: 0.1\ngrid: {speed.initial: [10, 20]}\n").runs
    assert base[0].digest() != base[1].digest()
    assert base[0].digest() == design("duration: 0.1\ngrid: {speed.initial: [10, 20]}\n"
                                      ).runs[0].digest()
    for text in ("duration: 0.2\ngrid: {speed.initial: [10, 20]}\n",
                 "duration: 0.1\nformat: mat\ngrid: {speed.initial: [10, 20]}\n",
                 "duration: 0.1\nchannels: [right/accel]\ngrid: {speed.initial: [10, 20]}\n",
                 "duration: 0.1\nseed: 9\ngrid: {speed.initial: [10, 20]}\n"):
        assert design(text).runs[0].digest() != base[0].digest(), text
    assert len(base[0].digest()) == 64


@pytest.mark.parametrize("text,message", [
    ("duration: 0.1\nrepeats: 0\n", "repeats: 0 must be finite and >= 1"),
    ("duration: 0.1\nrepeats: 1.5\n", "repeats: 1.5 must be a whole number"),
    ("duration: 0.1\nseed: -1\n", "seed: -1 must be finite and >= 0"),
    ("duration: true\n", "duration: True must be a number"),
    ("duration: .nan\n", "duration: nan must be finite and > 0"),
    ("duration: 0\n", "duration: 0 must be finite and > 0"),
    ("", "duration: required"),
    ("duration: 0.1\nchannels: []\n", "channels: expected a non-empty list"),
    ("duration: 0.1\ngrid: [1, 2]\n", "grid: expected a mapping"),
    ("duration: 0.1\ngrid: {speed.initial: []}\n", "grid.speed.initial: expected a non-empty"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 1]}\n", "repeats a value"),
    ("duration: 0.1\ngrid: {speed.initial: [1]}\nrandom: {speed.initial: {uniform: [1, 2]}}\n",
     "random.speed.initial: in the grid too"),
    ("duration: 0.1\nrandom: [1]\n", "random: expected a mapping"),
    ("duration: 0.1\nrandom: {speed.intial: {uniform: [1, 2]}}\n", "random.speed.intial: not a "
     "config key"),
    ("duration: 0.1\nrandom: {speed.initial: {uniform: []}}\n", "expected a non-empty list"),
    ("duration: 0.1\nrandom: {speed.initial: {uniform: [1, 2, 3]}}\n", "expected \\[lo, hi\\]"),
    ("duration: 0.1\nrandom: {speed.initial: {uniform: [2, 1]}}\n", "needs lo < hi"),
    ("duration: 0.1\nrandom: {speed.initial: {uniform: [1, 1]}}\n", "needs lo < hi"),
    ("duration: 0.1\nrandom: {speed.initial: {uniform: [1, 2], choice: [1]}}\n",
     "expected exactly one of"),
    ("duration: 0.1\nsplit: [test]\n", "split: expected"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 2]}\nsplit: {by: speed.initial, test: [3]}\n",
     "split.test: 3 is not among grid.speed.initial"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 2]}\nsplit: {by: speed.initial, test: [1], "
     "val: [1]}\n", "split.val: 1 is already in split test"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 2]}\nsplit: {by: speed.initial}\n",
     "split: give test"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 2]}\nsplit: {by: speed.initial, test: 1}\n",
     "split.test: expected a list"),
    ("duration: 0.1\ngrid: {speed.initial: [1, 2]}\nsplit: {by: speed.initial, test: [1], "
     "train: [2]}\n", "unknown key 'train'"),
    ("duration: 0.1\nsplit: {fractions: {train: 1.0}, by: x}\n", "split: "),
    ("duration: 0.1\nsplit: {fractions: {training: 1.0}}\n", "split.fractions: expected shares"),
    ("duration: 0.1\nsplit: {fractions: {train: 1.5, test: -0.5}}\n",
     "split.fractions.test: -0.5 must be finite and >= 0"),
    ("duration: 0.1\nsplit: {ratio: 1}\n", "split: expected 'by' or 'fractions'"),
    ("duration: 0.1\ngrid: {scenario: [7]}\n", "scenario: 7: expected a scenario file path"),
    ("duration: 0.1\ngrid: {sensor.seed: [1, 2]}\nrandom: {sensor.noise_stddev: "
     "{uniform: [-2, -1]}}\n", "grid: run 00000 \\(sensor.seed=1\\): sensor.noise_stddev"),
    ("duration: 0.1\nrandom: {sensor.noise_stddev: {uniform: [-2, -1]}}\n",
     "random: run 00000 \\(every run\\)"),
    ("- a\n", "expected a mapping"),
    ("duration: [0.1\n", "malformed YAML"),
])
def test_bad_designs_are_refused_with_the_key_and_what_is_allowed(text, message):
    if text.startswith("- ") or text.startswith("duration: [0.1"):
        with pytest.raises(DesignError, match=message):
            loads_design(text, HERE)
        return
    with pytest.raises(DesignError, match=f"^{HERE}: .*{message}"):
        design(text)


def test_a_design_over_the_run_limit_is_refused_before_expanding():
    assert MAX_RUNS == 1_000_000                # the docs' limit (datasets.md)
    n = 1001
    values = ", ".join(str(1 + i * 1e-3) for i in range(n))
    with pytest.raises(DesignError, match="grid: 1002001 runs: at most 1000000 in one design"):
        design(f"duration: 0.1\ngrid: {{speed.initial: [{values}], "
               f"rotor.eccentricity: [{', '.join(str(i * 1e-9) for i in range(n))}]}}\n")


def test_relative_paths_are_taken_from_the_design_file(tmp_path):
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "base.yaml").write_text((ROOT / "config" / "paper_jis6306.yaml")
                                                .read_text())
    (tmp_path / "cfg" / "s.yaml").write_text("events:\n  - {at: 0.05, speed: 200.0}\n")
    d = loads_design("base: cfg/base.yaml\nscenario: cfg/s.yaml\nduration: 0.1\n",
                     tmp_path / "d.yaml")
    assert d.runs[0].scenario_name == "cfg/s.yaml" and "speed: 200.0" in d.runs[0].scenario_yaml
    assert d.runs[0].base_yaml == (tmp_path / "cfg" / "base.yaml").read_text()
    with pytest.raises(DesignError, match="base: cannot read"):
        loads_design("base: nope.yaml\nduration: 0.1\n", Path(tmp_path / "d.yaml"))


def test_a_runs_sensor_seed_is_drawn_as_the_readme_defines_it():
    # docs/datasets.md: run i draws from SeedSequence(seed, (hash of its condition, repeat)), the
    # hash being the sha256 of the condition's JSON (sorted keys), first 8 bytes, >> 1;
    # the random factors come first, in key order, then sensor.seed from [0, 2**62).
    import hashlib
    d = design("duration: 0.1\nseed: 9\nrepeats: 2\ngrid: {speed.initial: [100.0, 200.0], "
               "fault.type: [inner]}\nrandom: {sensor.noise_stddev: {uniform: [0.1, 0.2]}}\n")
    for run in d.runs:
        blob = json.dumps(run.condition, sort_keys=True).encode()
        h = int(hashlib.sha256(blob).hexdigest()[:16], 16) // 2
        rng = np.random.default_rng(np.random.SeedSequence(9, spawn_key=(h, run.repeat)))
        assert run.overrides["sensor.noise_stddev"] == float(rng.uniform(0.1, 0.2))
        assert run.overrides["sensor.seed"] == int(rng.integers(2**62))


def test_the_order_the_grid_keys_are_written_in_changes_no_runs_draws():
    a = design("duration: 0.1\ngrid: {speed.initial: [100.0, 200.0], fault.type: [inner, ball]}\n"
               "split: {fractions: {train: 0.5, test: 0.5}}\n")
    b = design("duration: 0.1\ngrid: {fault.type: [inner, ball], speed.initial: [100.0, 200.0]}\n"
               "split: {fractions: {train: 0.5, test: 0.5}}\n")

    def by_condition(d):
        return {(r.condition["speed.initial"], r.condition["fault.type"]):
                (r.overrides["sensor.seed"], r.split) for r in d.runs}
    assert by_condition(a) == by_condition(b)


def test_a_runs_digest_does_not_depend_on_the_order_of_its_overrides():
    import dataclasses
    run = design("duration: 0.1\ngrid: {speed.initial: [100.0], fault.type: [inner]}\n").runs[0]
    reordered = dataclasses.replace(run, overrides=dict(reversed(run.overrides.items())))
    assert list(reordered.overrides) != list(run.overrides)
    assert reordered.digest() == run.digest()


def test_a_runs_digest_is_the_sha256_of_its_json_list_whatever_the_base():
    """The digest keeps the hash of its head per base; it is still the plain hash of the
    whole JSON list, so datasets made before keep resuming. Checked on a design with
    random draws, a scenario and a base with non-ASCII text (escaped in the JSON)."""
    import dataclasses
    import hashlib

    def plain(r):
        blob = json.dumps([r.base_yaml, r.overrides, r.duration, r.fmt, list(r.channels),
                           r.scenario_yaml, r.index], sort_keys=True, default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()
    d = design("duration: 0.1\nrepeats: 3\ngrid: {fault.type: [none, inner, ball]}\n"
               "random: {sensor.noise_stddev: {uniform: [0.0, 0.2]}}\n")
    runs = list(d.runs) + [dataclasses.replace(r, base_yaml=r.base_yaml + "# Ω é\n",
                                               scenario_yaml="events: []\n",
                                               channels=("right/accel", "t"), fmt="mat")
                           for r in d.runs[:4]]
    assert all(r.digest() == plain(r) for r in runs)
    assert len({r.digest() for r in runs}) == len(runs)


def test_a_design_and_its_runs_cannot_be_changed_once_validated():
    import dataclasses
    d = design("duration: 0.1\n")
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.runs[0].duration = 1e6
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.runs = ()


def test_the_design_seed_is_0_unless_given_and_must_be_whole():
    text = "duration: 0.1\nrepeats: 2\n"
    assert [r.overrides for r in design(text).runs] == \
        [r.overrides for r in design("seed: 0\n" + text).runs]
    with pytest.raises(DesignError, match="seed: 1.5 must be a whole number"):
        design("seed: 1.5\n" + text)


def test_fractions_give_the_extra_condition_to_the_largest_remainder():
    # 7 conditions at 0.6 / 0.25 / 0.15: 4.2, 1.75, 1.05 -> floors 4, 1, 1, and the one
    # left goes to the largest remainder (test's 0.75): 4, 1 val, 2 test.
    values = ", ".join(str(10.0 * (i + 1)) for i in range(7))
    for seed in range(5):
        d = design(f"duration: 0.1\nseed: {seed}\ngrid: {{speed.initial: [{values}]}}\n"
                   "split: {fractions: {train: 0.6, val: 0.15, test: 0.25}}\n")
        splits = [r.split for r in d.runs]
        assert [splits.count(s) for s in ("train", "val", "test")] == [4, 1, 2]


@pytest.mark.parametrize("text,message", [
    ("split: {fractions: [train]}\n", "split.fractions: expected shares of train, val, test"),
    ("split: {fractions: {}}\n", "split.fractions: expected shares of train, val, test"),
    ("grid: {speed.initial: [1, 2], fault.type: [inner]}\nsplit: {by: fault.diameter, "
     "test: [1]}\n", r"split.by: 'fault.diameter' must be one of the grid keys "
     r"\(speed.initial, fault.type\)"),
    ("split: {by: speed.initial, test: [1]}\n", r"grid keys \(none\)"),
    ("grid: {speed.initial: [1]}\nsplit: {by: speed.initial, test: [1], train: [2], all: 1}\n",
     "split: unknown keys 'all', 'train'; with 'by'"),
    ("colour: red\nflavour: 1\n", ": colour, flavour: unknown keys; a design has base"),
    ("colour: red\n", ": colour: unknown key; a design has base"),
    ("grid: {speed.initial: [1], fault.type: [inner]}\nrandom: {speed.initial: {uniform: "
     "[1, 2]}, fault.type: {choice: [ball]}}\n",
     "random.fault.type, random.speed.initial: in the grid too"),
])
def test_every_offending_key_is_named(text, message):
    with pytest.raises(DesignError, match=message):
        design("duration: 0.1\n" + text)


def test_a_bad_base_config_or_scenario_is_a_design_error_naming_it(tmp_path):
    (tmp_path / "base.yaml").write_text("bearing_sim:\n  ros__parameters:\n    colour: red\n")
    with pytest.raises(DesignError, match=r"d.yaml: base: .*base.yaml: unknown key 'colour'"):
        loads_design("base: base.yaml\nduration: 0.1\n", tmp_path / "d.yaml")
    (tmp_path / "s.yaml").write_text("events: [{at: -1, speed: 1}]\n")
    with pytest.raises(DesignError, match=r"d.yaml: scenario: s.yaml: events\[0\]"):
        design("scenario: s.yaml\n", tmp_path / "d.yaml")


def test_a_scenario_with_no_length_needs_a_duration(tmp_path):
    # At t = 0 it sets the speed the config starts at: nothing lasts.
    (tmp_path / "s.yaml").write_text("events: [{at: 0, speed: 300.0}]\n")
    with pytest.raises(DesignError, match="duration: scenario 's.yaml' has no length"):
        design("scenario: s.yaml\n", tmp_path / "d.yaml")
    assert design("scenario: s.yaml\nduration: 0.2\n", tmp_path / "d.yaml").runs[0].duration \
        == 0.2


def test_malformed_design_yaml_is_refused_with_its_line_and_column():
    with pytest.raises(DesignError) as err:
        loads_design("duration: 0.1\ngrid: {speed.initial: [1, 2}\n", HERE)
    text = str(err.value)
    assert text.startswith(f"{HERE}: malformed YAML at line 2, column ") and "\n" not in text


def test_the_run_limit_is_inclusive(monkeypatch):
    from bearing_sim_ros.datasets import design as module
    monkeypatch.setattr(module, "MAX_RUNS", 4)
    assert len(design("duration: 0.1\nrepeats: 4\n").runs) == 4
    with pytest.raises(DesignError, match="grid: 5 runs: at most 4 in one design"):
        design("duration: 0.1\nrepeats: 5\n")
