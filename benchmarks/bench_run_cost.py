"""A dataset run's fixed cost: what one short run costs on a worker, this tree against REV.

    .venv/bin/python benchmarks/bench_run_cost.py [--against REV] [--runs 20] [--rounds 5]
        [--seconds 0.02]

Each tree (REV from its own git worktree) runs ``--runs`` runs of a CWRU-like design
(``--seconds`` s each, 12 kHz, the right accelerometer, NPZ) through the worker's
``datasets.runner.execute`` in a fresh Python pinned to one core, after one warm-up
run (the kernel's cache, the imports). The two trees alternate for ``--rounds``
rounds. At 0.02 s a run is one block (50 blocks a second): its time is the fixed
cost (config, rest state, stability check, Rig, sensor chain, writing the file and
its sidecar) plus one block. Each round also times runs ten times as long, and
the line through the two (time against blocks) gives the fixed cost alone, its
intercept, and a block's cost, its slope.
Figures on a shared machine vary from run to run; compare the ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", default="8d5a535", metavar="REV")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--seconds", type=float, default=0.02)
    a = p.parse_args()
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
