"""Windows at scale: iterating a large dataset in bounded memory, and exporting 1,000 runs.

    .venv/bin/python benchmarks/bench_windows.py [--gb 10] [--runs 1000] [--out DIR]

1. Makes a 1,000-run design (CWRU's clean 12 kHz preset, 0.2 s each, both
   bearings' accelerometers, speed and angle) on 2 workers, and times
   ``bearing-sim dataset export`` of it at 1024 samples.
2. Grows a dataset to ``--gb`` GB of runs (48 kHz runs of 10 s, hard-linked
   under new names once a few are made, so the disk holds a few copies while
   the reader sees ``--gb`` GB of distinct files), then iterates every window
   of 4096 samples through ``WindowDataset`` and reports windows per second and
   the most resident memory seen while iterating (sampled every 500 windows).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.cli import main as cli  # noqa: E402
from bearing_sim_ros.datasets.design import load_design  # noqa: E402
from bearing_sim_ros.datasets.engine import run_design, write_manifest  # noqa: E402
from bearing_sim_ros.datasets.windows import WindowDataset  # noqa: E402


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def export_thousand(work: Path, runs: int) -> None:
    design = work / "thousand.yaml"
    design.write_text(f"""
base: {ROOT / 'config' / 'cwru_6205_de_12k.yaml'}
duration: 0.2
format: npz
channels: [right/accel, left/accel, shaft/speed, shaft/angle]
seed: 1
repeats: {runs // 8}
grid:
  fault.type: [none, inner, outer, ball]
  speed.initial: [150.0, 190.0]
random:
  installation.seed: {{integers: [0, 2147483647]}}
split: {{fractions: {{train: 0.7, val: 0.15, test: 0.15}}}}
""")
    t0 = time.perf_counter()
    s = run_design(load_design(design), work / "thousand", workers=2, progress=False)
    made = time.perf_counter() - t0
    t0 = time.perf_counter()
    cli(["dataset", "export", str(work / "thousand"), "--windows", "1024", "--format",
         "parquet", "--out", str(work / "thousand_1024"), "-q"])
    took = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in (work / "thousand_1024").rglob("*.parquet"))
    print(f"{s.runs} runs made in {made:.1f} s on 2 workers; dataset export at 1024: "
          f"{took:.1f} s, {size / 1e6:.1f} MB of shards")


def iterate_large(work: Path, gb: float) -> None:
    design = work / "large.yaml"
    design.write_text(f"""
base: {ROOT / 'config' / 'cwru_6205_de_12k.yaml'}
duration: 10.0
format: npz
channels: [right/accel, left/accel, shaft/speed, shaft/angle]
seed: 2
repeats: 2
grid:
  fault.type: [none, inner, outer, ball]
random:
  installation.seed: {{integers: [0, 2147483647]}}
split: {{fractions: {{train: 0.75, test: 0.25}}}}
""")
    out = work / "large"
    run_design(load_design(design), out, workers=2, progress=False)
    import pyarrow.parquet as pq

    rows = [r for r in pq.read_table(out / "manifest.parquet").to_pylist()]
    per_run = os.path.getsize(out / rows[0]["file"])
    copies = max(1, int(gb * 1e9 // (per_run * len(rows))))
    grown = []
    for c in range(copies):
        for r in rows:
            name = f"runs/{r['run_id']}_{c:05d}.npz"
            target = out / name
            if not target.exists():
                os.link(out / r["file"], target)
            grown.append({**r, "run_id": f"{r['run_id']}_{c:05d}", "file": name,
                          "installation.seed": int(r["installation.seed"]) + c})
    write_manifest(out, grown)
    total = sum(os.path.getsize(out / r["file"]) for r in grown)
    import psutil

    proc = psutil.Process()
    before = proc.memory_info().rss / 1e6
    ds = WindowDataset(out, length=4096, channels=("right/accel.y", "left/accel.y"),
                       normalise="mean-std")
    t0 = time.perf_counter()
    n, most = 0, before
    for x, _ in ds:
        n += 1
        if n % 500 == 0:
            most = max(most, proc.memory_info().rss / 1e6)
    took = time.perf_counter() - t0
    print(f"{len(grown)} runs, {total / 1e9:.1f} GB of files; {n} windows of 4096 in {took:.1f} s "
          f"({n / took:.0f} windows/s); resident memory while iterating at most {most:.0f} MB "
          f"({before:.0f} MB before the dataset was opened; the process's peak, making the "
          f"runs included, {peak_rss_mb():.0f} MB)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gb", type=float, default=10.0)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--out", help="work directory (default: a temporary one, removed)")
    args = ap.parse_args()
    work = Path(args.out or tempfile.mkdtemp(prefix="bench_windows_"))
    try:
        export_thousand(work, args.runs)
        iterate_large(work, args.gb)
    finally:
        if not args.out:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
