"""Cost of one metadata.yaml refresh (written every second while recording), with
PyYAML's pure-Python safe dumper and with libyaml's, measured in alternation.

    .venv/bin/python benchmarks/bench_metadata_yaml.py [--rounds 20]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bearing_sim_ros.io import recorder  # noqa: E402
from bearing_sim_ros.io.ros_types import TYPE_HASHES  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--writes", type=int, default=20, help="refreshes per round and dumper")
    a = p.parse_args()
    if not hasattr(yaml, "CSafeDumper"):
        sys.exit("this PyYAML has no libyaml: nothing to compare")
    with tempfile.TemporaryDirectory() as tmp:
        rec = recorder.BagRecorder(Path(tmp) / "bag", {"x": "y"})
        for k, kind in enumerate(sorted(TYPE_HASHES)):      # a topic of every type, twice
            for side in ("left", "right"):
                rec.write(f"/bearing_sim/{side}/t{k}", kind, 0.0, b"\0" * 64)
        times = {"SafeDumper": [], "CSafeDumper": []}
        for _ in range(a.rounds):
            for name in times:
                recorder.SAFE_DUMPER = getattr(yaml, name)
                t0 = time.perf_counter()
                for _ in range(a.writes):
                    rec._write_metadata_yaml("recording")
                times[name].append((time.perf_counter() - t0) / a.writes)
        rec.close()
    py, c = (statistics.median(times[n]) * 1e3 for n in ("SafeDumper", "CSafeDumper"))
    print(f"metadata.yaml refresh, {len(rec.topics)} topics, median of {a.rounds} alternating "
          f"rounds: SafeDumper {py:.2f} ms, CSafeDumper {c:.2f} ms -> {py / c:.1f}x faster; "
          f"at one refresh a second, {py / 10:.2f} % -> {c / 10:.2f} % of a core")


if __name__ == "__main__":
    main()
