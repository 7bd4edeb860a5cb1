"""The kernel alone, this tree's against REV's: time per right-hand side, calls alternating.

    .venv/bin/python benchmarks/bench_kernel.py --against REV [--calls 300] [--realism]

Both trees' packages live in one process (REV's copied in under another name),
both on numba's JIT, pinned to one core. Each tree's session is stepped 0.5 s,
then its kernel's inputs for the next block (a paper-case block of 960 samples
at 48 kHz, or with ``--realism`` every realism mechanism of the realistic preset
on, so the per-ball rows and depths are written too) are taken once, and the
two kernels are called on fresh copies of their own inputs in turn, ``--calls``
times each, order swapped every call. Both take the same number of RK4 steps
(checked), so the ratio of their times is the ratio of their time per
right-hand side (4 per step), breaks and drops included; the median of the
per-call ratios is the figure.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_offline import realism_overrides  # noqa: E402
from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

SCRIPT = """
import importlib, os, statistics, time
import numpy as np
os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
calls = {{}}
for name, pkg, tree, overrides in (("this tree", "bearing_sim_ros", {root!r}, {overrides!r}),
                                   ({label!r}, {pkg!r}, {other!r}, {overrides!r})):
    config = importlib.import_module(pkg + ".config")
    simulation = importlib.import_module(pkg + ".simulation")
    kernel = importlib.import_module(pkg + ".physics.kernel")
    s = simulation.Session(config.load_config(tree + "/config/paper_jis6306.yaml", overrides))
    for _ in s.run(0.5):
        pass
    captured = []
    real = kernel.advance
    def spy(*args, real=real):
        captured.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        return real(*args)
    simulation.kernel.advance = spy
    s.advance()
    simulation.kernel.advance = real
    calls[name] = (real, captured[0])
def once(name):
    fn, args = calls[name]
    fresh = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    t = time.perf_counter()
    steps = fn(*fresh)
    return time.perf_counter() - t, steps
for name in calls:
    once(name)
times = {{name: [] for name in calls}}
steps = {{}}
for c in range({calls}):
    for name in (list(calls) if c % 2 == 0 else list(calls)[::-1]):
        t, steps[name] = once(name)
        times[name].append(t)
assert len(set(steps.values())) == 1, steps
n = steps["this tree"]
ratios = [a / b for a, b in zip(times["this tree"], times[{label!r}])]
print(statistics.median(ratios), min(ratios), max(ratios),
      1e9 * statistics.median(times["this tree"]) / (4 * n),
      1e9 * statistics.median(times[{label!r}]) / (4 * n), n)
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", required=True, metavar="REV")
    p.add_argument("--calls", type=int, default=300)
    p.add_argument("--realism", action="store_true")
    a = p.parse_args()
    overrides = realism_overrides() if a.realism else {}
    with revision_tree(a.against) as (other, label), tempfile.TemporaryDirectory() as tmp:
        pkg = f"bearing_sim_ros_{label}"
        shutil.copytree(other / "bearing_sim_ros", Path(tmp) / pkg,
                        ignore=shutil.ignore_patterns("*.so", "__pycache__"))
        script = SCRIPT.format(root=str(ROOT), other=str(other), label=label, pkg=pkg,
                               overrides=overrides, calls=a.calls)
        env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{tmp}", BEARING_SIM_NO_AOT="1")
        out = subprocess.run([sys.executable, "-c", script], cwd=tmp, env=env, check=True,
                             capture_output=True, text=True).stdout.split()
    med, lo, hi, ours, theirs, steps = map(float, out[-6:])
    case = "every realism mechanism on" if a.realism else "paper case"
    print(f"the kernel, {case}, one block of {int(steps)} RK4 steps, {a.calls} calls of each "
          "in turn, one process, one pinned core, both on the JIT:")
    print(f"  time per right-hand side: median {med:.2f} of {label}'s per pair (pairs from "
          f"{lo:.2f} to {hi:.2f}); {ours:.1f} ns against {theirs:.1f} ns")


if __name__ == "__main__":
    main()
