"""The standard tasks: every shipped design holds out what its task names, and the
command trains, scores and prints the baselines."""

from collections import Counter

import pytest

from bearing_sim_ros.cli import main
from bearing_sim_ros.datasets.design import load_design
from bearing_sim_ros.diagnosis import tasks

from conftest import ROOT


@pytest.mark.parametrize("name", list(tasks.TASKS))
def test_every_task_design_holds_out_what_it_says_with_every_class_in_its_test(name):
    design = load_design(tasks.design_path(name))       # refuses an installation in two splits
    splits = Counter(r.split for r in design.runs)
    assert splits["train"] and splits["test"]
    test_classes = {r.overrides.get("fault.type", r.condition.get("fault.type"))
                    for r in design.runs if r.split == "test"}
    assert test_classes == {"none", "inner", "outer", "ball"}, name
    held = {"cross_speed": ("speed.initial", {181.16}),
            "cross_installation": ("installation.seed", {5, 6}),
            "noise_sweep": ("sensor.noise_stddev", {0.28, 0.84}),
            "variable_speed": ("fault.diameter", {3.556e-4})}
    if name in held:
        key, values = held[name]
        assert {r.overrides[key] for r in design.runs if r.split == "test"} == values
        assert not {r.overrides[key] for r in design.runs if r.split == "train"} & values


@pytest.mark.slow
def test_a_task_trains_scores_and_prints(tmp_path):
    design = tmp_path / "tiny.yaml"
    design.write_text(f"""
base: {ROOT / 'config' / 'cwru_realistic_12k.yaml'}
duration: 1.0
format: mat
seed: 5
repeats: 2
grid:
  fault.type: [none, outer]
  speed.initial: [188.18, 181.16]
random:
  installation.seed: {{integers: [0, 1000000]}}
  fault.start_angle: {{choice: [4.71238898]}}
split: {{by: speed.initial, test: [181.16]}}
""")
    result = tasks.run_task(design, tmp_path / "ds", workers=1)
    assert set(result) == {"fft", "envelope"}
    for parts in result.values():
        s = parts["test"]
        assert s.windows["all"][1] > 0 and 0.0 <= s.macro_f1() <= 100.0
    text = tasks.format_tasks({"tiny": result})
    rows = [ln for ln in text.splitlines() if ln.startswith("tiny ")]
    assert len(rows) == 2 and "macro-F1" in text


def test_an_unknown_task_is_one_line(capsys):
    assert main(["benchmark-tasks", "--task", "cross_load"]) == 2
    err = capsys.readouterr().err
    assert "task 'cross_load': one of cross_speed" in err and "Traceback" not in err
