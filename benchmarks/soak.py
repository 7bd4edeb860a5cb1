"""Soak: the live node with every sink, for minutes or hours; RSS slope, gaps and overruns.

    .venv/bin/python benchmarks/soak.py --minutes 60 [--no-record] [--no-rerun]
    .venv/bin/python benchmarks/soak.py --minutes 12 --real-time-factor 0   # as fast as it goes

Starts ``bearing_sim_node`` on the paper's case in real time with recording
(into a temporary directory; each finished 1 GiB file is deleted as the soak
goes, so the disk holds at most two) and rerun serving on
127.0.0.1, subscribes to the right accelerometer, and every ``--every``
seconds samples the node's RSS (from /proc), the blocks received and their
``seq`` gaps, and the node's overruns from ``/diagnostics``. It prints the
samples as it goes, then the RSS slope after the warm-up (least squares, MB
per hour), the gaps and the overruns per minute. With ``--real-time-factor 0``
the node runs as fast as it can (about 8x real time here), so an hour's
180,000 blocks take minutes; the slope is then also given per 180,000 blocks
the node published (from ``/diagnostics``). The subscriber may fall behind at
that rate, so its gaps count there are its own, not the node's.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from bearing_sim_ros.io.blocks import decode  # noqa: E402
from bearing_sim_ros.ros.convert import diagnostic_values  # noqa: E402
from rig_harness import stop  # noqa: E402 - SIGINT, then kill after a timeout

PAPER = ROOT / "config" / "paper_jis6306.yaml"


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def prune(bag: Path) -> int:
    """Delete the bag's finished .mcap files (all but the newest); returns their bytes."""
    files = sorted(bag.glob("*.mcap"), key=lambda f: int(f.stem.rsplit("_", 1)[1]))
    freed = 0
    for f in files[:-1]:
        freed += f.stat().st_size
        f.unlink()
    return freed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0)
    p.add_argument("--warmup", type=float, default=2.0, help="minutes left out of the slope")
    p.add_argument("--every", type=float, default=30.0, help="s between samples")
    p.add_argument("--no-record", action="store_true")
    p.add_argument("--no-rerun", action="store_true")
    p.add_argument("--real-time-factor", type=float, default=1.0,
                   help="the node's real_time_factor (0 = as fast as it goes)")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        args = ["--ros-args", "--params-file", str(PAPER),
                "-p", f"real_time_factor:={a.real_time_factor!r}"]
        if not a.no_record:
            args += ["-p", f"record_path:={Path(tmp) / 'bag'}", "-p", f"record_root:={tmp}"]
        if not a.no_rerun:
            args += ["-p", "rerun:=serve", "-p", "rerun_port:=9897"]
        node_proc = subprocess.Popen([str(Path(sys.executable).parent / "bearing_sim_node"),
                                      *args], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        rclpy.init()
        node = Node("soak_probe")
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=200)
        state = {"blocks": 0, "gaps": 0, "last": None, "overruns": 0, "published": 0}

        def on_block(msg):
            seq = decode(msg).seq
            if state["last"] is not None and seq != state["last"] + 1:
                state["gaps"] += seq - state["last"] - 1
            state["last"] = seq
            state["blocks"] += 1

        def on_diag(msg):
            values = diagnostic_values(msg.status[0])
            if "overruns" in values:
                state["overruns"] = int(values["overruns"])
            if "blocks_published" in values:
                state["published"] = int(values["blocks_published"])

        node.create_subscription(Float64MultiArray, "/bearing_sim/right/accel", on_block, qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
        samples = []
        recorded = 0
        start = time.monotonic()
        try:
            next_sample = start
            while time.monotonic() - start < 60.0 * a.minutes:
                rclpy.spin_once(node, timeout_sec=0.1)
                if time.monotonic() >= next_sample:
                    if node_proc.poll() is not None:
                        sys.exit(f"soak: the node exited with {node_proc.returncode}")
                    recorded += prune(Path(tmp) / "bag")
                    t = (time.monotonic() - start) / 60.0
                    samples.append((t, rss_mb(node_proc.pid), state["blocks"], state["gaps"],
                                    state["overruns"], state["published"]))
                    print(f"  {t:7.2f} min: RSS {samples[-1][1]:7.1f} MB, blocks "
                          f"{state['blocks']} (published {state['published']}), gaps "
                          f"{state['gaps']}, overruns {state['overruns']}", flush=True)
                    next_sample += a.every
        finally:
            stop(node_proc, timeout=30)
            recorded += sum(f.stat().st_size for f in (Path(tmp) / "bag").glob("*.mcap"))
            node.destroy_node()
            rclpy.try_shutdown()
    arr = np.array(samples)
    late = arr[arr[:, 0] >= a.warmup]
    slope = np.polyfit(late[:, 0], late[:, 1], 1)[0] * 60.0 if len(late) >= 3 else float("nan")
    minutes = arr[-1, 0]
    print(f"soak: {minutes:.1f} min, sinks: {'MCAP ' if not a.no_record else ''}"
          f"{'rerun serve' if not a.no_rerun else ''}")
    print(f"  RSS {late[0, 1]:.1f} -> {late[-1, 1]:.1f} MB after {a.warmup:g} min of warm-up; "
          f"slope {slope:+.2f} MB per hour (least squares over {len(late)} samples)")
    if a.real_time_factor != 1.0 and len(late) >= 3 and np.ptp(late[:, 5]) > 0:
        per_blocks = np.polyfit(late[:, 5], late[:, 1], 1)[0] * 180_000
        print(f"  at real_time_factor {a.real_time_factor:g}: {per_blocks:+.2f} MB per 180,000 "
              f"blocks published (an hour in real time); {int(arr[-1, 5])} blocks published")
    if not a.no_record:
        print(f"  recorded {recorded / 1e9:.2f} GB (finished files deleted as it went)")
    print(f"  blocks {int(arr[-1, 2])}, seq gaps {int(arr[-1, 3])}, overruns "
          f"{int(arr[-1, 4])} ({arr[-1, 4] / minutes:.1f} per minute)")


if __name__ == "__main__":
    main()
