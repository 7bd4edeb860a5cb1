"""Live cost of the reference detector: two bearings at 48 kHz, in real time.

    .venv/bin/python benchmarks/bench_detector.py [--seconds 30] [--config F]

Starts ``bearing_sim_node`` (real time, every topic) and ``envelope_detector``
(watching the left and right bearings, 1 s windows every 0.5 s) as
subprocesses, waits for the first verdicts, then measures over ``--seconds``:

* the detector's CPU use (user + system time over wall time, % of one core);
* the verdicts it published per bearing, against the two a second that
  keeping up means, and the lag of the last verdict behind the rig.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.node import Node  # noqa: E402

from bearing_sim_ros.ros.convert import diagnostic_values  # noqa: E402
from rig_harness import stop  # noqa: E402 - SIGINT, then kill after a timeout

BIN = Path(sys.executable).parent


def cpu_seconds(pid: int) -> float:
    """user + system CPU seconds of a process and its threads."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--config", default=str(ROOT / "config" / "paper_jis6306.yaml"))
    p.add_argument("extra", nargs="*", help="more detector ROS args, after --")
    a = p.parse_args()
    rig = subprocess.Popen([str(BIN / "bearing_sim_node"), "--ros-args", "--params-file",
                            a.config], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    det = subprocess.Popen([str(BIN / "envelope_detector"), "--ros-args", "-p",
                            "bearings:=[right, left]", *a.extra],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node("bench_detector")
    got = []
    node.create_subscription(DiagnosticArray, "/envelope_detector/diagnosis",
                             lambda m: got.extend((time.monotonic(), s.name, diagnostic_values(s))
                                                  for s in m.status), 100)
    try:
        end = time.monotonic() + 60
        while len({name for _, name, _ in got}) < 2:
            if time.monotonic() > end:
                raise SystemExit("no verdicts for both bearings within 60 s")
            rclpy.spin_once(node, timeout_sec=0.1)
        got.clear()
        wall0, cpu0 = time.monotonic(), cpu_seconds(det.pid)
        while time.monotonic() - wall0 < a.seconds:
            rclpy.spin_once(node, timeout_sec=0.1)
        wall, cpu = time.monotonic() - wall0, cpu_seconds(det.pid) - cpu0
    finally:
        for proc in (det, rig):
            stop(proc)
        node.destroy_node()
        rclpy.try_shutdown()
    per = {}
    for _, name, values in got:
        per.setdefault(name.rsplit(": ", 1)[-1], []).append(values)
    print(f"envelope_detector: two bearings at 48 kHz, real time, {a.seconds:g} s measured "
          f"({Path(a.config).name})")
    print(f"  CPU (detector process): {100 * cpu / wall:.1f} % of one core")
    for name, values in sorted(per.items()):
        spans = [float(v["window_end_s"]) for v in values]
        kinds = sorted({v["verdict"] for v in values})
        print(f"  {name}: {len(values)} verdicts ({len(values) / wall:.2f}/s; keeping up is "
              f"2.00/s), data {spans[0]:.1f}..{spans[-1]:.1f} s, verdicts {', '.join(kinds)}")


if __name__ == "__main__":
    main()
