"""Standard tasks, each with a baseline score: ``bearing-sim benchmark-tasks``.

Each task is a design shipped in ``designs/`` whose split holds out what the task
is about, and the two reference pipelines of :mod:`.sim2real` (random forests on
|FFT| windows and on envelope features) trained on its train split and scored on
its test split: accuracy and macro-F1 over the windows, and the accuracy per
class. A new model is compared with these on the same splits.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["TASKS", "design_path", "run_task", "format_tasks"]

#: name -> (design file, what the test split holds out)
TASKS = {
    "cross_speed": ("task_cross_speed.yaml", "1730 rpm (3 hp) held out; 1797-1750 rpm to train"),
    "cross_installation": ("task_cross_installation.yaml",
                           "two of six fitted bearings held out (installation.seed 5, 6)"),
    "noise_sweep": ("task_noise_sweep.yaml", "10x and 30x the calibrated sensor noise held out"),
    "variable_speed": ("task_variable_speed.yaml", "150 -> 450 -> 150 rad/s sweeps (the realistic rig), "
                       "the middle size held out; "
                       "the baselines read each run at its mean speed"),
    "sim2real": ("sim2real_cwru_12k.yaml", "held-out rig conditions and installations "
                 "(with --real DIR: real records too)"),
}


def design_path(name: str) -> Path:
    """The task's design: beside the source, or in a ROS install's share directory."""
    if name not in TASKS:
        raise ValueError(f"task {name!r}: one of {', '.join(TASKS)}")
    here = Path(__file__).resolve().parents[2] / "designs"
    shares = [Path(p) / "share" / "bearing_sim_ros" / "designs"
              for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for d in (here, *shares):
        if (d / TASKS[name][0]).is_file():
            return d / TASKS[name][0]
    raise ValueError(f"task {name!r}: designs/{TASKS[name][0]} not found")


def run_task(design, out_dir, *, workers=None, scheduler=None, real=None,
             progress=False) -> dict:
    """{pipeline: {"test": Scores, "real": Scores?}} for a task's design."""
    from ..datasets.design import load_design
    from ..datasets.engine import run_design
    from ..rig.config import loads
    from . import sim2real

    d = load_design(design)
    summary = run_design(d, out_dir, workers=workers, scheduler=scheduler, progress=progress)
    if summary.failed:
        raise RuntimeError(f"{summary.failed} runs of {design} failed; see "
                           f"{Path(out_dir) / 'manifest.csv'}")
    train, test = sim2real.load_rig_runs(out_dir, loads(d.runs[0].base_yaml))
    if not train or not test:
        raise ValueError(f"{design}: the task needs a train and a test split")
    out = {}
    for pipeline in sim2real.PIPELINES:
        model = sim2real.train(pipeline, train)
        out[pipeline] = {"test": sim2real.score(model, pipeline, test)}
        if real:
            out[pipeline]["real"] = sim2real.score(model, pipeline, real)
    return out


def format_tasks(results: dict) -> str:
    """``results[task][pipeline][part] = Scores``: one row per task, pipeline and part."""
    from .sim2real import CLASSES

    head = (f"{'task':19} {'pipeline':9} {'scored on':10} {'windows':>8} {'accuracy':>9} "
            f"{'macro-F1':>9}   " + "  ".join(f"{c:>6}" for c in CLASSES))
    lines = [head]
    for task, by_pipeline in results.items():
        for pipeline, parts in by_pipeline.items():
            for part, s in parts.items():
                n = s.windows.get("all", (0, 0))[1]
                acc = s.rate("all", "windows")
                per = "  ".join(f"{s.rate(c, 'windows'):6.1f}" if s.rate(c, "windows") is not None
                                else f"{'-':>6}" for c in CLASSES)
                lines.append(f"{task:19} {pipeline:9} {part:10} {n:>8} {acc:8.1f}% "
                             f"{s.macro_f1():8.1f}%   {per}")
    lines += ["", "accuracy and macro-F1 over the test windows (%); per class: the share of "
              "its windows called right (%)"]
    return "\n".join(lines)
