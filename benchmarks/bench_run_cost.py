"""A dataset run's fixed cost: what one short run costs on a worker, this tree against REV.

    .venv/bin/python benchmarks/bench_run_cost.py [--against REV] [--runs 20] [--rounds 5]
        [--seconds 0.02]
    .venv/bin/python benchmarks/bench_run_cost.py --against REV --interleave [--runs 400]

Each tree (REV from its own git worktree) runs ``--runs`` runs of a CWRU-like design
(``--seconds`` s each, 12 kHz, the right accelerometer, NPZ) through the worker's
``datasets.runner.execute`` in a fresh Python pinned to one core, after one warm-up
run (the kernel's cache, the imports). The two trees alternate for ``--rounds``
rounds. At 0.02 s a run is one block (50 blocks a second): its time is the fixed
cost (config, rest state, stability check, Rig, sensor chain, writing the file and
its sidecar) plus one block. Each round also times runs ten times as long, and
the line through the two (time against blocks) gives the fixed cost alone, its
intercept, and a block's cost, its slope.
With ``--interleave`` both trees run in one process (REV's package copied in
under another name, both on numba's JIT, since only this tree's package loads
its twins), one short and one long run of each tree in turn, order swapped every
time. This VM's speed changes from one second to the next, which the rounds of
whole processes cannot follow; here every window of 20 such turns gives each
tree's fixed cost a moment apart, and the median of the windows' ratios is the
figure.
Figures on a shared machine vary from run to run; compare the ratio.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_design import DESIGN  # noqa: E402 - the same CWRU-like design of short runs
from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

RUNS = """
import os, sys, tempfile, time
from pathlib import Path
os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
from bearing_sim_ros.datasets.design import loads_design
from bearing_sim_ros.datasets.runner import execute
tree = Path({tree!r})
design = loads_design({design!r}, tree / "designs" / "bench.yaml")
runs = design.runs[:{runs}]
with tempfile.TemporaryDirectory() as out:
    (Path(out) / "runs").mkdir()
    execute(runs[0], out)
    t = time.perf_counter()
    for spec in runs:
        row = execute(spec, out)
        assert row["status"] == "ok", row
    print((time.perf_counter() - t) / len(runs))
"""


def per_run(tree: Path, runs: int, seconds: float) -> float:
    repeats = -(-runs // 20)
    design = DESIGN.format(tree=tree, seconds=seconds, repeats=repeats)
    code = RUNS.format(tree=str(tree), design=design, runs=runs)
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, capture_output=True,
                         text=True, check=True, env=dict(os.environ, PYTHONPATH=str(tree)))
    return float(out.stdout.split()[-1])


INTERLEAVED = """
import importlib, os, statistics, sys, tempfile, time
from pathlib import Path
os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
trees = {{"this tree": ("bearing_sim_ros", {root!r}), {label!r}: ({pkg!r}, {other!r})}}
runners, specs = {{}}, {{}}
for name, (pkg, tree) in trees.items():
    design = importlib.import_module(pkg + ".datasets.design")
    runners[name] = importlib.import_module(pkg + ".datasets.runner").execute
    specs[name] = [design.loads_design({design_short!r}.replace("@TREE@", tree),
                                       Path(tree) / "designs" / "bench.yaml").runs,
                   design.loads_design({design_long!r}.replace("@TREE@", tree),
                                       Path(tree) / "designs" / "bench.yaml").runs]
with tempfile.TemporaryDirectory() as tmp:
    outs = {{}}
    for name in trees:
        outs[name] = Path(tmp) / name.replace(" ", "_")
        (outs[name] / "runs").mkdir(parents=True)
        for k in range(2):
            for spec in specs[name][k][:3]:             # warm-up: imports, compiled kernels
                runners[name](spec, str(outs[name]))
    times = {{name: ([], []) for name in trees}}
    for i in range({runs}):
        order = list(trees) if i % 2 == 0 else list(trees)[::-1]
        for name in order:
            for k in range(2):
                spec = specs[name][k][i % len(specs[name][k])]
                t = time.perf_counter()
                row = runners[name](spec, str(outs[name]))
                times[name][k].append(time.perf_counter() - t)
                assert row["status"] == "ok", row
    def fixed(short, long):
        s, l = statistics.fmean(short), statistics.fmean(long)
        return s - (l - s) / ({blocks_long} - {blocks_short}) * {blocks_short}
    ratios, ours, theirs = [], [], []
    for w in range(0, {runs} - 19, 20):
        a = fixed(*(t[w:w + 20] for t in times["this tree"]))
        b = fixed(*(t[w:w + 20] for t in times[{label!r}]))
        ours.append(a); theirs.append(b); ratios.append(a / b)
    short = [statistics.median(times[n][0]) for n in trees]
    print(statistics.median(ratios), min(ratios), max(ratios), statistics.median(ours),
          statistics.median(theirs), short[0], short[1], len(ratios))
"""


def interleaved(rev: str, runs: int, seconds: float) -> None:
    """This tree and ``rev`` in one process, a run of each in turn (see the docstring)."""
    long = 10 * seconds
    with revision_tree(rev) as (other, label), tempfile.TemporaryDirectory() as tmp:
        pkg = f"bearing_sim_ros_{label}"
        shutil.copytree(other / "bearing_sim_ros", Path(tmp) / pkg,
                        ignore=shutil.ignore_patterns("*.so", "__pycache__"))
        repeats = -(-runs // 20)
        script = INTERLEAVED.format(
            root=str(ROOT), other=str(other), label=label, pkg=pkg, runs=runs,
            design_short=DESIGN.format(tree="@TREE@", seconds=seconds, repeats=repeats),
            design_long=DESIGN.format(tree="@TREE@", seconds=long, repeats=repeats),
            blocks_short=round(seconds * 50), blocks_long=round(long * 50))
        env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{tmp}", BEARING_SIM_NO_AOT="1")
        out = subprocess.run([sys.executable, "-c", script], cwd=tmp, env=env, check=True,
                             capture_output=True, text=True).stdout.split()
        med, lo, hi, ours, theirs, short, short_other = map(float, out[-8:-1])
        windows = int(out[-1])
        print(f"{runs} turns of a {seconds:g} s and a {long:g} s run of each tree (CWRU-like, "
              f"12 kHz, NPZ) through execute(), one process, one pinned core, both on the JIT:")
        print(f"  fixed cost (intercept): median {med:.2f} of {label}'s over {windows} windows "
              f"of 20 turns (windows from {lo:.2f} to {hi:.2f}); {1e3 * ours:.2f} ms against "
              f"{1e3 * theirs:.2f} ms")
        print(f"  per run of {seconds:g} s (median): {1e3 * short:.2f} ms against "
              f"{1e3 * short_other:.2f} ms -> {short / short_other:.2f} of it")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", default="8d5a535", metavar="REV")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seconds", type=float, default=0.02)
    p.add_argument("--interleave", action="store_true",
                   help="both trees in one process, a run of each in turn (--runs turns)")
    a = p.parse_args()
    if a.interleave:
        interleaved(a.against, a.runs, a.seconds)
        return
    long = 10 * a.seconds
    blocks = (round(a.seconds * 50), round(long * 50))
    with revision_tree(a.against) as (other, label):
        trees = {"this tree": ROOT, label: other}
        times = {name: [] for name in trees}
        fixed = {name: [] for name in trees}
        for r in range(a.rounds):
            for name, tree in trees.items():
                short, longer = per_run(tree, a.runs, a.seconds), per_run(tree, a.runs, long)
                slope = (longer - short) / (blocks[1] - blocks[0])
                times[name].append(short)
                fixed[name].append(short - slope * blocks[0])
                print(f"  round {r + 1} {name:>9}: {1e3 * short:6.2f} ms a run of {a.seconds:g} s,"
                      f" {1e3 * longer:6.2f} ms of {long:g} s: fixed {1e3 * fixed[name][-1]:.2f}"
                      f" ms, {1e3 * slope:.3f} ms a block", flush=True)
    new, old = (statistics.median(times[n]) for n in trees)
    fnew, fold = (statistics.median(fixed[n]) for n in trees)
    print(f"{a.runs} runs of {a.seconds:g} s and of {long:g} s (CWRU-like, 12 kHz, NPZ) through "
          f"execute(), one core, median of {a.rounds} alternating rounds:")
    print(f"  per run of {a.seconds:g} s: {1e3 * new:.2f} ms against {1e3 * old:.2f} ms for "
          f"{label} -> {new / old:.2f} of it")
    print(f"  fixed cost (intercept): {1e3 * fnew:.2f} ms against {1e3 * fold:.2f} ms -> "
          f"{fnew / fold:.2f} of it")


if __name__ == "__main__":
    main()
