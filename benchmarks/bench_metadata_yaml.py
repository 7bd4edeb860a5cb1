"""Cost of one metadata.yaml refresh (written every second while recording).

    .venv/bin/python benchmarks/bench_metadata_yaml.py [--rounds 20]
    .venv/bin/python benchmarks/bench_metadata_yaml.py --against REV --files 1,100,1000

The first form compares PyYAML's pure-Python safe dumper with libyaml's, in
alternation, on a recording of 10 topics. The second measures the refresh of a
recording already split into N files (a long run: at the default 1 GiB split,
48 kHz makes about 15 files an hour), in this tree and in REV (a git worktree),
each in its own process, the two alternating round by round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.io import recorder  # noqa: E402
from bearing_sim_ros.io.ros_types import TYPE_HASHES  # noqa: E402
from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

#: Run in a tree's own process: a recording split into N files, then the time of one
#: refresh (s, median of the writes), printed as JSON.
SPLIT = """
import json, statistics, sys, tempfile, time
from pathlib import Path
from bearing_sim_ros.io.recorder import BagRecorder
files, writes = int(sys.argv[1]), int(sys.argv[2])
with tempfile.TemporaryDirectory() as tmp:
    rec = BagRecorder(Path(tmp) / "bag", {"config": "x"})
    for k in range(files - 1):
        for side in ("left", "right"):
            rec.write(f"/bearing_sim/{side}/accel", "std_msgs/msg/Float64MultiArray",
                      k * 240.0, b"\\0" * 64)
        rec._rotate()
        (Path(tmp) / "bag" / rec.files[-2].name).unlink()
    times = []
    for _ in range(writes):
        t0 = time.perf_counter()
        rec._write_metadata_yaml("recording")
        times.append(time.perf_counter() - t0)
    size = (Path(tmp) / "bag" / "metadata.yaml").stat().st_size
    rec.close()
print(json.dumps({"s": statistics.median(times), "bytes": size}))
"""


def dumpers(rounds: int, writes: int) -> None:
    if not hasattr(yaml, "CSafeDumper"):
        sys.exit("this PyYAML has no libyaml: nothing to compare")
    with tempfile.TemporaryDirectory() as tmp:
        rec = recorder.BagRecorder(Path(tmp) / "bag", {"x": "y"})
        for k, kind in enumerate(sorted(TYPE_HASHES)):      # a topic of every type, twice
            for side in ("left", "right"):
                rec.write(f"/bearing_sim/{side}/t{k}", kind, 0.0, b"\0" * 64)
        times = {"SafeDumper": [], "CSafeDumper": []}
        for _ in range(rounds):
            for name in times:
                recorder.SAFE_DUMPER = getattr(yaml, name)
                t0 = time.perf_counter()
                for _ in range(writes):
                    rec._write_metadata_yaml("recording")
                times[name].append((time.perf_counter() - t0) / writes)
        rec.close()
    py, c = (statistics.median(times[n]) * 1e3 for n in ("SafeDumper", "CSafeDumper"))
    print(f"metadata.yaml refresh, {len(rec.topics)} topics, median of {rounds} alternating "
          f"rounds: SafeDumper {py:.2f} ms, CSafeDumper {c:.2f} ms -> {py / c:.1f}x faster; "
          f"at one refresh a second, {py / 10:.2f} % -> {c / 10:.2f} % of a core")


def split(tree: Path, files: int, writes: int) -> dict:
    out = subprocess.run([sys.executable, "-c", SPLIT, str(files), str(writes)], cwd=tree,
                         env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.splitlines()[-1])


def against(rev: str, counts: list[int], rounds: int, writes: int) -> None:
    with revision_tree(rev) as (other, label):
        print(f"metadata.yaml refresh of a recording split into N files, this tree vs "
              f"{label}, median of {rounds} alternating rounds of {writes} refreshes:")
        for n in counts:
            got = {"new": [], "old": []}
            for _ in range(rounds):
                for key, tree in (("new", ROOT), ("old", other)):
                    got[key].append(split(tree, n, writes))
            new, old = (statistics.median(r["s"] for r in got[k]) for k in ("new", "old"))
            size = got["new"][0]["bytes"]
            print(f"  {n:6d} files ({size / 1e3:8.1f} kB): {new * 1e3:8.2f} ms vs "
                  f"{old * 1e3:8.2f} ms -> {old / new:6.1f}x faster; at one refresh a "
                  f"second {new * 100:.2f} % vs {old * 100:.2f} % of a core", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=None,
                   help="alternating rounds (default 20, or 3 with --against)")
    p.add_argument("--writes", type=int, default=20, help="refreshes per round and variant")
    p.add_argument("--against", metavar="REV",
                   help="compare with REV on recordings split into --files files")
    p.add_argument("--files", default="1,100,1000",
                   help="comma-separated file counts for --against")
    a = p.parse_args()
    if a.against:
        against(a.against, [int(n) for n in a.files.split(",")], a.rounds or 3, a.writes)
    else:
        dumpers(a.rounds or 20, a.writes)


if __name__ == "__main__":
    main()
