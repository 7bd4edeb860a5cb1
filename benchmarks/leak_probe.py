"""Memory probe: the node's per-block path without ROS, as fast as it goes.

    .venv/bin/python benchmarks/leak_probe.py record --blocks 100000 [--every 5000]

Replays 100 blocks of the paper's case (fresh ``seq`` and times each pass) through
the message stream and the sinks a mode names, much faster than real time, so an
hour of the live node's blocks (180,000) takes minutes. Every ``--every`` blocks
it prints the RSS, the anonymous memory before and after ``malloc_trim(0)``
(glibc), and pymalloc's arenas, then the slope of the anonymous memory (after the
first tenth) in MB per 180,000 blocks. Modes:

- ``none``: messages built, nothing encoded;
- ``cdr``: every message CDR-encoded too;
- ``record-sync``: recorded by a ``RecordingSink`` on this thread (files split at
  ``--max-bytes``, the node's 1 GiB by default; finished ones deleted as it goes);
- ``record``: the same behind the node's ``ThreadedSink`` writer thread;
- ``rerun``: a ``RerunSink`` serving on 127.0.0.1 behind its writer thread;
- ``rerun-save``: the same sink saving to an ``.rrd`` file instead (no server, no
  network stream), emptied as it goes; without rerun's footer, as the node saves,
  unless ``--footer`` (whose chunk manifest the SDK holds in memory to the end).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import dataclasses
import io
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.rig.config import load_config  # noqa: E402
from bearing_sim_ros.io.recorder import BagRecorder, RecordingSink, recording_metadata  # noqa: E402
from bearing_sim_ros.io.sink_thread import ThreadedSink  # noqa: E402
from bearing_sim_ros.rig.frontend import Rig  # noqa: E402

MODES = ("none", "cdr", "record-sync", "record", "rerun", "rerun-save")


def memory() -> dict:
    """RSS and anonymous memory (MB) from /proc/self/smaps_rollup."""
    out = {}
    for line in Path("/proc/self/smaps_rollup").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("Rss", "Anonymous"):
            out[key] = int(value.split()[0]) / 1024
    return out


def arenas() -> int:
    """pymalloc's arenas in use, from sys._debugmallocstats() (written to fd 2)."""
    with tempfile.TemporaryFile(mode="w+") as tmp:
        saved = os.dup(2)
        try:
            sys.stderr.flush()
            os.dup2(tmp.fileno(), 2)
            sys._debugmallocstats()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        m = re.search(r"# arenas allocated current\s*=\s*([\d,]+)", tmp.read())
    return int(m.group(1).replace(",", "")) if m else -1


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=MODES)
    p.add_argument("--blocks", type=int, default=100_000)
    p.add_argument("--every", type=int, default=5_000)
    p.add_argument("--footer", action="store_true",
                   help="rerun-save: keep rerun's footer (as simulate --rrd does)")
    p.add_argument("--max-bytes", type=int, default=1 << 30,
                   help="split the recording into files of this size (record_max_bytes)")
    a = p.parse_args()
    try:
        trim = ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        trim = None
    cfg = load_config(ROOT / "config" / "paper_jis6306.yaml")
    rig = Rig(cfg)
    pool = [rig.session.advance() for _ in range(100)]
    truth = rig.session.ground_truth()
    stream = rig.stream
    n = pool[0].n
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        sinks = []
        if a.mode in ("record", "record-sync"):
            rec = RecordingSink(BagRecorder(bag, recording_metadata(cfg, source="probe",
                                                                    node="/bearing_sim"),
                                            max_bytes=a.max_bytes))
            sinks.append(rec if a.mode == "record-sync" else ThreadedSink(rec, name="rec"))
        if a.mode == "rerun":
            from bearing_sim_ros.io.rerun_sink import RerunSink
            sinks.append(ThreadedSink(RerunSink(cfg, "serve", "", port=9893, web_port=9894),
                                      name="rr"))
        rrd = Path(tmp) / "probe.rrd"
        if a.mode == "rerun-save":
            from bearing_sim_ros.io.rerun_sink import RerunSink
            sinks.append(ThreadedSink(RerunSink(cfg, "save", str(rrd), footer=a.footer), name="rr"))
        samples = []
        for i in range(a.blocks + 1):
            block = dataclasses.replace(pool[i % len(pool)], seq=i, start=i * n)
            out = stream.block_messages(block, truth)
            if a.mode == "cdr":
                for m in out:
                    m.cdr
            for s in sinks:
                if hasattr(s, "set_truth"):         # as the node calls them
                    s.set_truth(truth)
                s.write(block, out)
            if rrd.exists() and i % 500 == 0:
                os.truncate(rrd, 0)         # the file stays open: keep the disk empty
            if bag.exists() and i % 500 == 0:
                for f in sorted(bag.glob("*.mcap"), key=lambda f: f.stat().st_mtime)[:-1]:
                    f.unlink()
            if i % a.every == 0:
                for s in sinks:
                    if hasattr(s, "drain"):
                        s.drain()
                    if a.mode.startswith("rerun"):
                        # The SDK queues what it has not yet sent or written: faster than
                        # real time that queue would grow, so empty it before measuring.
                        s.flush(timeout=60.0)
                before = memory()
                if trim is not None:
                    trim(0)
                after = memory()
                samples.append((i, before["Anonymous"]))
                print(f"{i:8d} blocks  RSS {before['Rss']:7.1f} MB  anon {before['Anonymous']:7.1f}"
                      f" MB  after malloc_trim {after['Anonymous']:7.1f} MB  pymalloc arenas "
                      f"{arenas()}", flush=True)
        with contextlib.redirect_stderr(io.StringIO()):
            for s in sinks:
                s.close()
    b = np.array(samples[max(1, len(samples) // 10):])
    if len(b) >= 3:
        slope = np.polyfit(b[:, 0], b[:, 1], 1)[0] * 180_000
        files = f", {len(rec.recorder.files)} files" if a.mode.startswith("record") else ""
        print(f"{a.mode}: anonymous memory {slope:+.2f} MB per 180,000 blocks (an hour of the "
              f"live node), least squares over {len(b)} samples{files}")


if __name__ == "__main__":
    main()
