"""Live node: CPU use, block latency and losses at 48 kHz in real time.

    .venv/bin/python benchmarks/bench_node.py [--seconds 60] [-- EXTRA ROS ARGS]

Starts ``bearing_sim_node`` on the paper's case as a subprocess (real time,
every topic), subscribes to every topic from this process, and reports:

* the node's CPU use (user + system time over wall time, % of one core);
* block latency p50 / p99 seen by the subscriber: arrival time minus the
  time the block's last sample was due, relative to the best block (the
  clocks of the two processes are the same monotonic clock, but the node's
  pacing anchor is not known here, so the smallest observed delay is taken
  as zero);
* the node's own p50 / p99 publication lateness and overruns (/diagnostics);
* lost blocks (gaps in ``seq``) and the ``dropped`` counter.

Extra arguments after ``--`` go to the node, e.g. ``-- -p imu_rate:=1000.0``.
``--rigs N`` starts 1, 2, ... N rigs (namespaces ``/rig0``...) pinned to one
core (``--core``, the probe runs on the others) and reports how many keep real
time with 0 lost blocks. ``--record`` measures twice in one run, without and with ``record_path``, and
prints the recording overhead; ``--markers`` does the same with ``markers:=true``
(and first times one MarkerArray in this process). ``--against REV`` measures this tree and REV (a
git worktree of it) in alternation and prints the CPU ratio.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from bearing_sim_ros.io import messages  # noqa: E402
from bearing_sim_ros.io.blocks import decode  # noqa: E402
from bearing_sim_ros.ros.convert import MSG_CLASSES, diagnostic_values  # noqa: E402
from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

PAPER = ROOT / "config" / "paper_jis6306.yaml"


def cpu_seconds(pid: int) -> float:
    """user + system CPU seconds of a process and its threads."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds of each thread of a process, summed by thread name (``comm``)."""
    out: dict[str, float] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            name = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:                    # the thread ended meanwhile
            continue
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / \
            os.sysconf("SC_CLK_TCK")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--warmup", type=float, default=5.0)
    parser.add_argument("--record", action="store_true",
                        help="also measure with recording on, and print the overhead")
    parser.add_argument("--full", action="store_true",
                        help="measure plain, + recording, + recording and rerun serve "
                             "(with --against: plain and recording + rerun serve)")
    parser.add_argument("--against", metavar="REV",
                        help="measure this tree and REV (a git worktree of it) in alternation, "
                             "plain, and print the CPU ratio")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds (--against)")
    parser.add_argument("--rigs", type=int, metavar="N",
                        help="start 1, 2, ... N rigs in namespaces /rig0.. on one core and "
                             "report how many keep real time with 0 lost blocks")
    parser.add_argument("--core", type=int, default=0, help="the core the rigs share (--rigs)")
    parser.add_argument("--threads", action="store_true",
                        help="also print the node's CPU per thread (pacing, record-writer, "
                             "rerun-writer, DDS and rerun SDK threads...)")
    parser.add_argument("--viewer", action="store_true",
                        help="with rerun serving (--full): connect a viewer (a rerun gRPC "
                             "client) after the warm-up, and check the server still serves "
                             "at the end")
    parser.add_argument("--markers", action="store_true",
                        help="also measure with markers:=true and print the markers' cost")
    parser.add_argument("node_args", nargs="*")
    args = parser.parse_args()
    rclpy.init()
    import tempfile
    if args.rigs:
        try:
            rigs(args)
        finally:
            rclpy.try_shutdown()
        return
    if args.against:
        try:
            against(args)
        finally:
            rclpy.try_shutdown()
        return
    try:
        if args.markers:
            per_array, per_second = marker_cost()
            print(f"markers, in process: {per_array * 1e3:.2f} ms to build and serialize one "
                  f"MarkerArray, {per_second * 100:.2f} % of one core at "
                  "5 arrays a second")
        base = measure(args, args.node_args)
        if args.markers:
            mk = measure(args, [*args.node_args, "-p", "markers:=true"])
            print(f"  markers overhead     : {mk - base:+.1f} % of one core "
                  f"({base:.1f} % -> {mk:.1f} %)")
        if args.record or args.full:
            with tempfile.TemporaryDirectory() as tmp:
                bag = Path(tmp) / "bag"
                rec = measure(args, [*args.node_args, "-p", f"record_path:={bag}"])
                size = sum(p.stat().st_size for p in bag.iterdir())
            print(f"  recording overhead   : {rec - base:+.1f} % of one core "
                  f"({base:.1f} % -> {rec:.1f} %); bag {size / 1e6:.0f} MB, "
                  f"{size / 1e6 / (args.seconds + args.warmup):.2f} MB/s")
        if args.full:
            with tempfile.TemporaryDirectory() as tmp:
                bag = Path(tmp) / "bag"
                full = measure(args, [*args.node_args, "-p", f"record_path:={bag}",
                                      "-p", "rerun:=serve", "-p", "rerun_port:=9899"])
            print(f"  every topic + MCAP + rerun serve: {full:.1f} % of one core "
                  f"(rerun adds {full - rec:+.1f} %; the rerun server is a separate process, "
                  "not counted)")
    finally:
        rclpy.try_shutdown()


def marker_cost(rounds: int = 200) -> tuple[float, float]:
    """(s per MarkerArray built and serialized, s of CPU per simulated second at 5 Hz)."""
    from bearing_sim_ros.rig.config import load_config
    from bearing_sim_ros.io.cdr import encode
    from bearing_sim_ros.io.messages import MARKER_ARRAY
    from bearing_sim_ros.io.scene import MarkerStream
    from bearing_sim_ros.rig.frontend import Rig

    cfg = load_config(PAPER, {"markers": True})
    rig = Rig(cfg)
    blocks = [rig.session.advance() for _ in range(60)]
    truth = rig.session.ground_truth()
    stream = MarkerStream(cfg, True)
    for b in blocks:               # fill the orbit history
        stream.messages(b, truth)
    last = blocks[-1]
    t = last.t0 + last.n / last.sample_rate
    start = time.process_time()
    for _ in range(rounds):
        encode(MARKER_ARRAY, {"markers": stream.markers(last, truth, t)})
    per_array = (time.process_time() - start) / rounds
    return per_array, per_array * 5.0


def against(args) -> None:
    """The node from this tree and from ``args.against``, alternately; the CPU ratio.

    Plain, and with ``--full`` also with MCAP and rerun serve, each variant
    alternating between the trees in every round.
    """
    import statistics
    import tempfile

    with revision_tree(args.against) as (other, _):
        trees = {"this tree": None, args.against: other}
        variants = {"plain": lambda d: []}
        if args.full:
            variants["MCAP + rerun serve"] = lambda d: [
                "-p", f"record_path:={Path(d) / 'bag'}",
                "-p", "rerun:=serve", "-p", "rerun_port:=9899"]
        cpu = {(v, name): [] for v in variants for name in trees}
        for r in range(args.rounds):
            for v, extra in variants.items():
                for name, tree in trees.items():
                    print(f"-- round {r + 1}, {v}, {name}")
                    with tempfile.TemporaryDirectory() as d:
                        cpu[v, name].append(measure(args, [*args.node_args, *extra(d)],
                                                    tree=tree))
        for v in variants:
            new, old = (statistics.median(cpu[v, name]) for name in trees)
            print(f"median CPU, {v}: this tree {new:.1f} %, {args.against} {old:.1f} % of "
                  f"one core -> {new / old:.2f} of it")


def rigs(args) -> None:
    """1..N rigs sharing one core: which counts keep real time with nothing lost."""
    cores = sorted(os.sched_getaffinity(0))
    if args.core not in cores:
        sys.exit(f"--core {args.core}: this process may use cores {cores}")
    others = [c for c in cores if c != args.core]
    if others:                        # the probe must not steal from the rigs' core
        os.sched_setaffinity(0, others)
    exe = Path(sys.executable).parent / "bearing_sim_node"
    carried = 0
    print(f"rigs on core {args.core}: paper case, 48 kHz, every topic, real time, "
          f"{args.seconds:g} s measured after {args.warmup:g} s; probe on cores {others}")
    for n in range(1, args.rigs + 1):
        procs = [subprocess.Popen(
            ["taskset", "-c", str(args.core), str(exe), "--ros-args", "--params-file",
             str(PAPER), "-r", f"__ns:=/rig{k}", *args.node_args],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for k in range(n)]
        node = Node(f"rigs_probe_{n}")
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=100)
        seqs = {k: [] for k in range(n)}
        diags = {}
        for k in range(n):
            node.create_subscription(MSG_CLASSES[messages.FLOAT64_MULTI_ARRAY],
                                     f"/rig{k}/bearing_sim/right/accel",
                                     lambda m, k=k: seqs[k].append(decode(m).seq), qos)

        def on_diag(msg):
            for st in msg.status:
                diags[st.hardware_id] = diagnostic_values(st)

        node.create_subscription(MSG_CLASSES[messages.DIAGNOSTIC_ARRAY], "/diagnostics",
                                 on_diag, qos)
        try:
            deadline = time.monotonic() + 120
            while any(not v for v in seqs.values()) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            end_warm = time.monotonic() + args.warmup
            while time.monotonic() < end_warm:
                rclpy.spin_once(node, timeout_sec=0.05)
            first = {k: len(v) for k, v in seqs.items()}
            cpu0 = [cpu_seconds(p.pid) for p in procs]
            wall0 = time.monotonic()
            sim0 = {h: float(d["sim_time_s"]) for h, d in diags.items()}
            while time.monotonic() < wall0 + args.seconds:
                rclpy.spin_once(node, timeout_sec=0.05)
            wall = time.monotonic() - wall0
            cpu = [100 * (cpu_seconds(p.pid) - c) / wall for p, c in zip(procs, cpu0)]
            sim1 = {h: float(d["sim_time_s"]) for h, d in diags.items()}
        finally:
            for p in procs:
                p.send_signal(signal.SIGINT)
            for p in procs:
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
            node.destroy_node()
        lost = received = 0
        for k, v in seqs.items():
            window = np.array(v[first[k]:])
            received += window.size
            lost += int(np.sum(np.diff(window) - 1)) if window.size > 1 else 0
        # Each rig's achieved rate: simulated seconds over wall seconds between two
        # /diagnostics; blocks expected from wall time alone catch a rig that stalled.
        expected = n * 50.0 * wall
        rtf = [(sim1[h] - sim0[h]) / wall for h in sim1 if h in sim0]
        dropped = sum(int(d["dropped_blocks"]) for d in diags.values())
        overruns = sum(int(d["overruns"]) for d in diags.values())
        ok = lost == 0 and dropped == 0 and received >= 0.98 * expected and \
            len(rtf) == n and min(rtf) >= 0.98
        print(f"  {n} rig{'s' if n > 1 else ' '}: CPU {sum(cpu):5.1f} % of the core "
              f"({', '.join(f'{c:.0f}' for c in cpu)}), blocks {received} of {expected:.0f} "
              f"expected, lost {lost}, dropped {dropped}, overruns {overruns}, achieved RTF "
              f"min {min(rtf) if rtf else float('nan'):.3f} -> {'ok' if ok else 'NOT real time'}",
              flush=True)
        if not ok:
            break
        carried = n
    print(f"one core carries {carried} real-time rig{'s' if carried != 1 else ''} at 48 kHz "
          "with 0 lost blocks")


def start_viewer(node_args):
    """A viewer on the served stream (``rerun download`` subscribes as a viewer does), or
    None where the node does not serve."""
    import tempfile

    port = next((a.split(":=")[1] for a in node_args if a.startswith("rerun_port:=")), None)
    if "rerun:=serve" not in node_args or port is None:
        return None
    from bearing_sim_ros.io.rerun_server import rerun_cli

    out = tempfile.TemporaryDirectory()
    proc = subprocess.Popen([rerun_cli(), "download", f"rerun+http://127.0.0.1:{port}/proxy",
                             "-o", out.name], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    return proc, out, int(port)


def stop_viewer(viewer) -> str:
    """Whether the viewer was still receiving at the end, and how much it received."""
    import socket

    proc, out, port = viewer
    with socket.socket() as s:
        serving = s.connect_ex(("127.0.0.1", port)) == 0
    alive = proc.poll() is None
    proc.terminate()
    proc.wait(timeout=10)
    size = sum(f.stat().st_size for f in Path(out.name).iterdir())
    out.cleanup()
    return (f"connected through the window: {'yes' if alive and serving else 'NO'}, server "
            f"{'serving' if serving else 'GONE'}, {size / 1e6:.1f} MB received")


def measure(args, node_args, tree: Path | None = None) -> float:
    """Run the node once with ``node_args`` (from ``tree``'s code if given); return CPU %."""
    exe = Path(sys.executable).parent / "bearing_sim_node"
    env = dict(os.environ, PYTHONPATH=str(tree)) if tree is not None else None
    proc = subprocess.Popen([str(exe), "--ros-args", "--params-file", str(PAPER),
                             *node_args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    node = Node("bench_probe")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST, depth=100)
    arrivals, diags = [], []
    counts = {}

    def on_block(msg):
        arrivals.append((time.monotonic(), decode(msg)))

    for topic, kind in messages.TOPICS.items():
        name = f"/bearing_sim/{topic}"
        counts[name] = 0
        if topic == "right/accel":
            node.create_subscription(MSG_CLASSES[kind], name, on_block, qos)
        else:
            node.create_subscription(MSG_CLASSES[kind], name,
                                     lambda m, n=name: counts.__setitem__(n, counts[n] + 1), qos)
    node.create_subscription(MSG_CLASSES[messages.DIAGNOSTIC_ARRAY], "/diagnostics",
                             lambda m: diags.append(diagnostic_values(m.status[0])), qos)
    try:
        while not arrivals:
            rclpy.spin_once(node, timeout_sec=0.1)
        end_warm = time.monotonic() + args.warmup
        while time.monotonic() < end_warm:
            rclpy.spin_once(node, timeout_sec=0.05)
        first = len(arrivals)
        diag0 = len(diags)
        viewer = start_viewer(node_args) if getattr(args, "viewer", False) else None
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        threads0 = thread_cpu(proc.pid) if getattr(args, "threads", False) else {}
        end = wall0 + args.seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        cpu1, wall1 = cpu_seconds(proc.pid), time.monotonic()
        if viewer is not None:
            viewer_report = stop_viewer(viewer)
        threads1 = thread_cpu(proc.pid) if threads0 else {}
        last = len(arrivals)
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline:        # one more /diagnostics
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        node.destroy_node()

    window = arrivals[first:last]
    recv = np.array([t for t, _ in window])
    t_end = np.array([b.t_end for _, b in window])
    delay = recv - t_end
    latency = delay - delay.min()
    period = 1.0 / 50.0
    seqs = np.array([b.seq for _, b in window])
    gaps = int(np.sum(np.diff(seqs) - 1))
    d = diags[-1] if diags else {}
    cpu = 100 * (cpu1 - cpu0) / (wall1 - wall0)
    print(f"node: paper case, 48 kHz, every topic, real time, {args.seconds:g} s measured "
          f"after {args.warmup:g} s warm-up; node args {' '.join(node_args) or 'none'}")
    print(f"  CPU (node process)   : {cpu:5.1f} % of one core")
    print(f"  blocks received      : {len(window)} ({len(window) / (wall1 - wall0):.2f}/s), "
          f"lost {gaps}, dropped field max {max(b.dropped for _, b in window)}")
    print(f"  latency at subscriber: p50 {np.percentile(latency, 50) * 1e3:.2f} ms, "
          f"p99 {np.percentile(latency, 99) * 1e3:.2f} ms "
          f"({np.percentile(latency, 99) / period:.2f} block periods), above the best block")
    if d:
        print(f"  node /diagnostics    : achieved RTF {float(d['real_time_factor_achieved']):.4f},"
              f" lateness p50 {float(d['latency_p50_blocks']):.2f} / p99 "
              f"{float(d['latency_p99_blocks']):.2f} block periods, overruns {d['overruns']}, "
              f"dropped {d['dropped_blocks']}, re-anchors {d['re_anchors']}")
        # The counter runs from start-up; the window's own share is what a steady
        # recording sees (the first /diagnostics of the window is at most 1 s into it).
        if diag0 > 0:
            during = int(d["overruns"]) - int(diags[diag0 - 1]["overruns"])
            print(f"  overruns             : {during} in the measured {args.seconds:g} s, "
                  f"{int(d['overruns']) - during} from start-up through the warm-up")
    if viewer is not None:
        print(f"  viewer               : {viewer_report}")
    if threads1:
        span = wall1 - wall0
        share = {k: 100 * (v - threads0.get(k, 0.0)) / span for k, v in threads1.items()}
        print("  CPU per thread       : " + ", ".join(
            f"{k} {v:.1f} %" for k, v in sorted(share.items(), key=lambda kv: -kv[1])
            if v >= 0.05))
    if proc.returncode != 0:
        print(f"  node exited with {proc.returncode}:\n{out}")
    return cpu


if __name__ == "__main__":
    main()
