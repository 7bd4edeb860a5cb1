"""A design of many short runs, end to end on 2 workers: this tree against REV.

    .venv/bin/python benchmarks/bench_design.py [--against REV] [--runs 1000]
        [--seconds 0.2] [--workers 2] [--rounds 3]

Each round runs ``bearing-sim dataset`` on the same design (``--runs`` runs of
``--seconds`` s, CWRU-like at 12 kHz, the right accelerometer, NPZ) once with this
tree and once with REV (a git worktree of it, its ahead-of-time twins built as
`make` builds them), in alternation, into a fresh directory each time. The figure
is the command's whole wall time: start-up, design, cluster, runs, manifest. Short
runs are where a design's costs per run (config, rest state, files, Dask's task)
outweigh the simulation; compare the ratio, which one run of this script measures
in alternation, not figures from different runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

DESIGN = """\
base: {tree}/config/cwru_6205_de_12k.yaml
duration: {seconds}
format: npz
channels: [right/accel]
seed: 1
repeats: {repeats}
grid:
  fault.type: [none, inner, outer, ball]
  speed.initial: [188.18, 185.56, 183.26, 181.16, 180.0]
random:
  sensor.noise_stddev: {{uniform: [0.02, 0.2]}}
"""


def _in_tree(tree: Path, args, **kw):
    return subprocess.run([sys.executable, *args], cwd=tree, check=True, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(tree)), **kw)


def end_to_end(tree: Path, runs: int, seconds: float, workers: int, tmp: Path) -> float:
    """Wall seconds of ``bearing-sim dataset`` for the design, in a fresh directory."""
    design = tmp / f"design-{tree.name}.yaml"
    design.write_text(DESIGN.format(tree=tree, seconds=seconds, repeats=-(-runs // 20)))
    out = Path(tempfile.mkdtemp(dir=tmp))
    start = time.perf_counter()
    _in_tree(tree, ["-m", "bearing_sim_ros.cli", "dataset", str(design), "--out",
                    str(out / "ds"), "-j", str(workers), "-q"])
    wall = time.perf_counter() - start
    made = len(list((out / "ds" / "runs").glob("*.npz")))
    if made != -(-runs // 20) * 20:
        raise RuntimeError(f"{tree}: {made} runs made, not {runs}")
    return wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", default="8d5a535", metavar="REV")
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--seconds", type=float, default=0.2)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    with revision_tree(a.against) as (other, label), tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": ROOT, label: other}
        for tree in trees.values():          # each tree as `make` runs it: twins built
            if (tree / "bearing_sim_ros" / "aot.py").is_file():
                subprocess.run([sys.executable, "-m", "bearing_sim_ros.physics.aot"], cwd=tree,
                               env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True)
            end_to_end(tree, 40, a.seconds, a.workers, Path(tmp))   # caches, page cache
        walls = {name: [] for name in trees}
        for r in range(a.rounds):
            for name, tree in trees.items():
                walls[name].append(end_to_end(tree, a.runs, a.seconds, a.workers, Path(tmp)))
                print(f"  round {r + 1} {name:>9}: {walls[name][-1]:6.2f} s", flush=True)
    new, old = (walls[n] for n in trees)
    ratios = [o / n for n, o in zip(new, old)]
    print(f"{a.runs} runs of {a.seconds:g} s (CWRU-like, 12 kHz, NPZ), bearing-sim dataset -j "
          f"{a.workers}, end to end, {a.rounds} alternating rounds:")
    print(f"  this tree {statistics.median(new):.2f} s, {label} {statistics.median(old):.2f} s "
          f"(medians); {label}'s time over this tree's, per round: "
          f"{', '.join(f'{x:.2f}' for x in ratios)} -> {statistics.median(ratios):.2f}x faster")


if __name__ == "__main__":
    main()
