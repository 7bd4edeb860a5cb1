"""The rerun dashboard's cost per block, in-process, without the node around it.

    .venv/bin/python benchmarks/bench_dashboard.py                 # this tree
    .venv/bin/python benchmarks/bench_dashboard.py --against REV   # and REV, in alternation

Steps the paper case for the blocks first, then feeds them to a serving
RerunSink (its own rerun server on 127.0.0.1, a free port), as the node's
rerun-writer thread does, and prints the CPU per block of the writing thread
and of the whole process (the rerun SDK's threads add theirs), after a
warm-up, plus where the thread's time goes. Each measurement runs in a fresh
process on one pinned core.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PARTS = ("_flush_series", "_log_spectrum", "_log_orbits", "_log_bearing", "_ring_orbits",
         "_ring_spectrum")


def child(blocks: int, warmup: int) -> dict:
    """Measure in this process (the tree on sys.path); returns the figures."""
    import collections

    from bearing_sim_ros.rig.config import load_config
    from bearing_sim_ros.io import rerun_sink
    from bearing_sim_ros.rig.frontend import Rig

    config = load_config(ROOT / "config" / "paper_jis6306.yaml")
    rig = Rig(config)
    data = [rig.step()[0] for _ in range(warmup + blocks)]
    spent = collections.Counter()

    def timed(name, func):
        def run(*args, **kwargs):
            start = time.thread_time()
            try:
                return func(*args, **kwargs)
            finally:
                spent[name] += time.thread_time() - start
        return run

    for name in PARTS:
        if hasattr(rerun_sink.RerunSink, name):
            setattr(rerun_sink.RerunSink, name, timed(name, getattr(rerun_sink.RerunSink, name)))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sink = rerun_sink.RerunSink(config, "serve", port=port)
    decimator = getattr(sink, "_decimator", None)
    if decimator is not None:
        decimator.process = timed("anti-alias filter", decimator.process)
    try:
        for block in data[:warmup]:
            sink.write(block)
        spent.clear()
        thread0, process0 = time.thread_time(), time.process_time()
        for block in data[warmup:]:
            sink.write(block)
        thread = (time.thread_time() - thread0) / blocks
        process = (time.process_time() - process0) / blocks
    finally:
        sink.close()
    return {"thread_ms": 1e3 * thread, "process_ms": 1e3 * process,
            "parts_ms": {k: 1e3 * v / blocks for k, v in spent.most_common()}}


def measure(tree: Path, args) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = ["taskset", "-c", str(args.core), sys.executable, str(HERE / "bench_dashboard.py"),
           "--child", "--blocks", str(args.blocks), "--warmup", str(args.warmup)]
    out = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def show(label: str, m: dict) -> None:
    parts = ", ".join(f"{k.strip('_').replace('_', ' ')} {v:.3f}" for k, v in
                      m["parts_ms"].items())
    print(f"  {label}: thread {m['thread_ms']:.3f} ms/block, process {m['process_ms']:.3f} "
          f"ms/block ({parts})", flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--blocks", type=int, default=400, help="blocks measured (50 a second)")
    p.add_argument("--warmup", type=int, default=100)
    p.add_argument("--against", metavar="REV", help="also measure REV, in alternation")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--core", type=int, default=0)
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.blocks, args.warmup)))
        return 0
    print(f"rerun dashboard (serve), paper case, {args.blocks} blocks after {args.warmup}, "
          f"core {args.core}")
    if not args.against:
        show("this tree", measure(ROOT, args))
        return 0
    sys.path.insert(0, str(HERE))
    from revision import revision_tree

    with revision_tree(args.against) as (other, label):
        trees = {"this tree": ROOT, label: other}
        got = {name: [] for name in trees}
        for r in range(args.rounds):
            for name, tree in trees.items():
                got[name].append(measure(tree, args))
                show(f"round {r + 1} {name:>9}", got[name][-1])
        for key in ("thread_ms", "process_ms"):
            new, old = (statistics.median(m[key] for m in got[n]) for n in trees)
            print(f"median {key[:-3]:7s}: {new:.3f} vs {old:.3f} ms/block -> {new / old:.2f} "
                  "of it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
