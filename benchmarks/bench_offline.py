"""Offline speed of the paper case, against a naive transcription, in one run.

    .venv/bin/python benchmarks/bench_offline.py [--seconds 10]
    .venv/bin/python benchmarks/bench_offline.py --against REV [--rounds 3] [--realism] [--jit]
    .venv/bin/python benchmarks/bench_offline.py --against REV --interleave --rounds 40 --seconds 1 [--realism]
    .venv/bin/python benchmarks/bench_offline.py --profile [--realism]

Prints:
  * real-time factor of the paper case (48 kHz, all channels, one core);
  * the same for scipy solve_ivp (RK45, numpy right-hand side, max_step 5 us)
    over a shorter span, and the ratio of the two;
  * the accuracy at the default step (relative RMS against half the step);
  * process start-up to the first block, with a cold and a warm compile cache.
With ``--realism`` this tree runs the paper case with every realism mechanism
of ``config/cwru_realistic_12k.yaml`` on (the transmission path, the machine
background, intermittent ball contact and an installation), and REV the plain
paper case: what the mechanisms cost.
Figures on a shared machine vary from run to run; compare the ratios.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.rig.config import load_config  # noqa: E402
from bearing_sim_ros.physics.defects import compression_drop, window_angle  # noqa: E402
from bearing_sim_ros.physics.reference import ReferenceModel  # noqa: E402
from bearing_sim_ros.rig.session import Session, concatenate  # noqa: E402
from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

PAPER = ROOT / "config" / "paper_jis6306.yaml"
REALISTIC = ROOT / "config" / "cwru_realistic_12k.yaml"


def realism_overrides() -> dict:
    """Every realism key of the realistic preset, for the paper case."""
    flat = load_config(REALISTIC).flat()
    return {k: v for k, v in flat.items()
            if k.split(".")[0] in ("path", "background", "installation")
            or (k.startswith("fault.ball_") and k != "fault.ball_index")}


def pin_one_core() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def session_rtf(cfg, seconds: float) -> float:
    session = Session(cfg)
    session.advance()                       # compile / load the cache outside the timing
    start = time.perf_counter()
    for _ in session.run(seconds):
        pass
    return seconds / (time.perf_counter() - start)


def profile(cfg, seconds: float) -> dict:
    """Where a session's time goes: the kernel (per RK4 right-hand side), each realism
    part that is on, the accelerometer chain, and the rest of the session (s)."""
    from bearing_sim_ros.rig import session as simulation
    from bearing_sim_ros.physics import background, path, sensor

    parts = {"kernel": (simulation.kernel, "advance"),
             "path": (path, "_transmit"),
             "lines and running noise": (background.Background, "lines"),
             "random force and impacts": (background.Background, "forces"),
             "accelerometer chain": (sensor.SensorChain, "measure")}
    spent = dict.fromkeys(parts, 0.0)
    originals = {name: getattr(owner, attr) for name, (owner, attr) in parts.items()}

    def timed(name):
        real = originals[name]

        def wrapper(*args, **kw):
            t0 = time.perf_counter()
            result = real(*args, **kw)
            spent[name] += time.perf_counter() - t0
            return result
        return wrapper

    session = Session(cfg)
    session.advance()
    for name, (owner, attr) in parts.items():
        setattr(owner, attr, timed(name))
    try:
        steps0 = session.steps
        start = time.perf_counter()
        for _ in session.run(seconds):
            pass
        total = time.perf_counter() - start
    finally:
        for name, (owner, attr) in parts.items():
            setattr(owner, attr, originals[name])
    steps = session.steps - steps0
    shares = {name: t / total for name, t in spent.items() if t > 0}
    shares["rest of the session"] = 1.0 - sum(shares.values())
    return {"total": total, "kernel": spent["kernel"], "steps": steps,
            "rhs_ns": 1e9 * spent["kernel"] / (4 * steps),
            "outside": 1.0 - spent["kernel"] / total, "shares": shares,
            "steps_per_sample": steps / (seconds * cfg.sampling.rate)}


def recording_rate(cfg, seconds: float) -> tuple[float, float]:
    """(simulated s per wall s, MB per simulated s) of the CLI's --record path."""
    from bearing_sim_ros.io.recorder import BagRecorder, RecordingSink, recording_metadata
    from bearing_sim_ros.rig.frontend import Rig

    with tempfile.TemporaryDirectory() as tmp:
        rig = Rig(cfg)
        rig.session.advance()
        sink = RecordingSink(BagRecorder(Path(tmp) / "bag", recording_metadata(
            cfg, source="bench", node="/bearing_sim"), compression=cfg.rig.record_compression,
            chunk_size=cfg.rig.record_chunk_size))
        n = int(seconds * cfg.sampling.block_rate)
        start = time.perf_counter()
        for _ in range(n):
            block, messages = rig.step()
            sink.write(block, messages)
        sink.close()
        wall = time.perf_counter() - start
        size = sum(p.stat().st_size for p in (Path(tmp) / "bag").iterdir())
    return n / cfg.sampling.block_rate / wall, size / 1e6 / (n / cfg.sampling.block_rate)


def naive_rtf(cfg, seconds: float) -> float:
    from scipy.integrate import solve_ivp

    f, b = cfg.fault, cfg.bearing
    beta = window_angle("inner", f.diameter, f.angle_mode, b.pitch_diameter, b.ball_diameter,
                        b.contact_angle, b.inner_race_diameter)
    ref = ReferenceModel(cfg.rotor, b, cfg.speed.initial, beta,
                         compression_drop(f.diameter, f.depth, b.ball_diameter), f.bearing,
                         f.start_angle)
    y0 = Session(cfg).state.copy()
    t_eval = np.arange(int(seconds * cfg.sampling.rate)) / cfg.sampling.rate
    start = time.perf_counter()
    solve_ivp(ref.rhs, (0.0, t_eval[-1]), y0, method="RK45", max_step=5e-6, t_eval=t_eval)
    return seconds / (time.perf_counter() - start)


def accuracy(cfg) -> float:
    runs = []
    for step in (cfg.sampling.max_step, cfg.sampling.max_step / 2):
        c = cfg.with_overrides({"sampling.max_step": step})
        data = concatenate(Session(c).run(1.3))
        runs.append({k: v[int(0.3 * c.sampling.rate):] for k, v in data.items()})
    worst = 0.0
    for ch in ("right/accel", "right/velocity", "right/displacement", "right/force"):
        for ax in (0, 1):
            a, b = runs[0][ch][:, ax], runs[1][ch][:, ax]
            worst = max(worst, float(np.sqrt(np.mean((a - b) ** 2)) / np.std(b)))
    return worst


def startup(cache_dir: str | None) -> float:
    env = dict(os.environ)
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = cache_dir
    code = ("import time; t=time.perf_counter(); from bearing_sim_ros.rig.session import Session;"
            "from bearing_sim_ros.rig.config import load_config;"
            f"Session(load_config({str(PAPER)!r})).advance(); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return float(out.stdout.strip().splitlines()[-1])


# -- same-run comparison against another revision ----------------------------------------

SESSION_RTF = """
import os, sys, time
os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.rig.session import Session
s = Session(load_config({config!r}, {overrides!r})); s.advance()
t = time.perf_counter()
for _ in s.run({seconds}):
    pass
print({seconds} / (time.perf_counter() - t))
"""

FIRST_BLOCK = """
import time; t = time.perf_counter()
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.rig.session import Session
Session(load_config({config!r}, {overrides!r})).advance(); print(time.perf_counter() - t)
"""


#: Set by ``--jit``: every tree runs on numba's JIT, its ahead-of-time twins ignored.
JIT_ONLY = {}


def _in_tree(tree: Path, args: list[str], **kw) -> subprocess.CompletedProcess:
    """Run Python with ``tree`` first on the path (and as cwd, which would shadow it)."""
    env = dict(os.environ, PYTHONPATH=str(tree), **JIT_ONLY)
    return subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True,
                          text=True, check=True, **kw)


def measure_tree(tree: Path, seconds: float, overrides: dict | None = None) -> dict:
    """One round of the three figures for the code in ``tree`` (with config ``overrides``)."""
    config = str(tree / "config" / "paper_jis6306.yaml")
    overrides = overrides or {}
    rtf = float(_in_tree(tree, ["-c", SESSION_RTF.format(config=config, seconds=seconds,
                                                         overrides=overrides)])
                .stdout.split()[-1])
    sets = ["--set", *(f"{k}={v}" for k, v in overrides.items())] if overrides else []
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        _in_tree(tree, ["-m", "bearing_sim_ros.cli", "simulate", "--config", config, "-d", "10",
                        "--out", str(Path(tmp) / "run.npz"), "-q", *sets],
                 preexec_fn=lambda: os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]}))
        whole = time.perf_counter() - start
    first = float(_in_tree(tree, ["-c", FIRST_BLOCK.format(config=config, overrides=overrides)])
                  .stdout.split()[-1])
    return {"session": rtf, "simulate": whole, "first": first}


def against(rev: str, rounds: int, seconds: float, realism: bool = False) -> None:
    """This tree and ``rev`` (a git worktree of it), measured in alternation."""
    with revision_tree(rev) as (other, label):
        trees = {"this tree": ROOT, label: other}
        ours = realism_overrides() if realism else {}
        if not JIT_ONLY:
            # Each tree as `make` runs it: with its ahead-of-time twins built (a tree
            # without them, or whose build fails, runs on the JIT, as it would there).
            for tree in trees.values():
                if (tree / "bearing_sim_ros" / "aot.py").is_file():
                    subprocess.run([sys.executable, "-m", "bearing_sim_ros.physics.aot"], cwd=tree,
                                   env=dict(os.environ, PYTHONPATH=str(tree)),
                                   capture_output=True)
        for name, tree in trees.items():   # compile each tree's kernel cache first
            measure_tree(tree, 1.0, ours if tree is ROOT else None)
        results = {name: [] for name in trees}
        for r in range(rounds):
            for name, tree in trees.items():
                results[name].append(measure_tree(tree, seconds,
                                                  ours if tree is ROOT else None))
                m = results[name][-1]
                print(f"  round {r + 1} {name:>9}: session {m['session']:5.1f}x real time, "
                      f"simulate -d 10 --out {m['simulate']:.2f} s, first block "
                      f"{m['first']:.2f} s", flush=True)
        med = {name: {k: statistics.median(m[k] for m in rs) for k in rs[0]}
               for name, rs in results.items()}
        new, old = med["this tree"], med[label]
        print(f"median of {rounds} alternating rounds, one pinned core:")
        print(f"  session            : {new['session']:.1f}x vs {old['session']:.1f}x real "
              f"time -> {new['session'] / old['session']:.2f}x faster")
        # This VM's speed changes by up to 2x from one minute to the next: the ratio of
        # each round's two runs, taken back to back, is the steadier figure.
        pairs = [a["session"] / b["session"] for a, b in zip(results["this tree"],
                                                              results[label])]
        print(f"  session, per round : median {statistics.median(pairs):.2f}x of {label} "
              f"(rounds {', '.join(f'{p:.2f}' for p in pairs)})")
        print(f"  simulate -d 10 --out: {new['simulate']:.2f} s vs {old['simulate']:.2f} s "
              f"-> {old['simulate'] / new['simulate']:.2f}x faster")
        print(f"  warm start to first block: {new['first']:.2f} s vs {old['first']:.2f} s "
              f"-> {new['first'] / old['first']:.2f} of it")


INTERLEAVED = """
import os, statistics, sys, time
os.sched_setaffinity(0, {{sorted(os.sched_getaffinity(0))[0]}})
import importlib
ours, theirs = (importlib.import_module(name) for name in ("bearing_sim_ros", {pkg!r}))
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.rig.session import Session
other_config = importlib.import_module({pkg!r} + ".config")
other_sim = importlib.import_module({pkg!r} + ".simulation")
sessions = {{"this tree": Session(load_config({config!r}, {overrides!r})),
            {label!r}: other_sim.Session(other_config.load_config({other_cfg!r}))}}
for s in sessions.values():
    s.advance()
    for _ in s.run(0.2):
        pass
times = {{name: [] for name in sessions}}
for r in range({rounds}):
    order = list(sessions) if r % 2 == 0 else list(sessions)[::-1]
    for name in order:
        t = time.perf_counter()
        for _ in sessions[name].run({seconds}):
            pass
        times[name].append(time.perf_counter() - t)
pairs = [b / a for a, b in zip(times["this tree"], times[{label!r}])]
print(statistics.median(pairs), min(pairs), max(pairs),
      {seconds} / min(times["this tree"]), {seconds} / min(times[{label!r}]))
"""


def interleaved(rev: str, rounds: int, seconds: float, realism: bool) -> None:
    """This tree and ``rev`` in one process, on the JIT, alternating short runs.

    This VM's speed jumps between about 17x and 28x from one second to the next
    (a process pinned to one core sees it switch mid-run), which swamps a
    comparison of whole processes taken one after the other. Here both trees'
    sessions live in one process (``rev``'s package copied in under another
    name), and runs of ``seconds`` alternate, so each ratio compares two runs a
    moment apart.
    """
    with revision_tree(rev) as (other, label), tempfile.TemporaryDirectory() as tmp:
        pkg = f"bearing_sim_ros_{label}"
        shutil.copytree(other / "bearing_sim_ros", Path(tmp) / pkg,
                        ignore=shutil.ignore_patterns("*.so", "__pycache__"))
        script = INTERLEAVED.format(pkg=pkg, label=label, rounds=rounds, seconds=seconds,
                                    config=str(PAPER),
                                    overrides=realism_overrides() if realism else {},
                                    other_cfg=str(other / "config" / "paper_jis6306.yaml"))
        env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{tmp}", BEARING_SIM_NO_AOT="1")
        out = subprocess.run([sys.executable, "-c", script], cwd=tmp, env=env, check=True,
                             capture_output=True, text=True).stdout.split()
        med, lo, hi, best, best_other = map(float, out[-5:])
        print(f"{rounds} alternating runs of {seconds:g} s each, one process, one pinned core, "
              "both on the JIT:")
        print(f"  session: median {med:.2f}x of {label} per pair (pairs from {lo:.2f} to "
              f"{hi:.2f}); best runs {best:.1f}x vs {best_other:.1f}x real time")


def print_profile(cfg, seconds: float) -> None:
    p = profile(cfg, seconds)
    print(f"  profile          : {p['rhs_ns']:.0f} ns per right-hand side (4 per RK4 step, "
          f"{p['steps_per_sample']:.2f} steps per sample, defect-window breaks included); "
          f"{100 * p['outside']:.1f} % of the session's time outside the kernel")
    print("  by part          : " + ", ".join(f"{name} {100 * share:.1f} %"
                                               for name, share in p["shares"].items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated span")
    parser.add_argument("--naive-seconds", type=float, default=0.02)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--against", metavar="REV", help="measure this tree and REV in "
                        "alternation (session, simulate -d 10 --out, first block) and print "
                        "the ratios; nothing else")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds for --against")
    parser.add_argument("--profile", action="store_true", help="only the kernel profile")
    parser.add_argument("--interleave", action="store_true", help="with --against: both "
                        "trees' sessions in one process on the JIT, short runs alternating "
                        "(the session figure only; steadier on a VM whose speed jumps)")
    parser.add_argument("--jit", action="store_true", help="with --against: both trees on "
                        "the JIT alone (BEARING_SIM_NO_AOT=1); by default each builds and "
                        "runs its ahead-of-time twins, as make does")
    parser.add_argument("--realism", action="store_true", help="with --against or --profile: "
                        "this tree "
                        "with every realism mechanism on")
    args = parser.parse_args()
    if args.profile:
        pin_one_core()
        print_profile(load_config(PAPER, realism_overrides() if args.realism else None),
                      args.seconds)
        return
    if args.against and args.interleave:
        what = " (this tree with every realism mechanism on)" if args.realism else ""
        print(f"this tree against {args.against}: paper case, 48 kHz{what}")
        interleaved(args.against, args.rounds, args.seconds, args.realism)
        return
    if args.against:
        what = " (this tree with every realism mechanism on)" if args.realism else ""
        if args.jit:
            JIT_ONLY["BEARING_SIM_NO_AOT"] = "1"
        how = "JIT only" if args.jit else "ahead-of-time twins built in both"
        print(f"this tree against {args.against}: paper case, 48 kHz{what}; {how}")
        against(args.against, args.rounds, args.seconds, args.realism)
        return
    pin_one_core()
    cfg = load_config(PAPER)
    print(f"paper case: {cfg.sampling.rate} Hz, block {cfg.sampling.block_size}, "
          f"max_step {cfg.sampling.max_step:g} s, one core")
    rtfs = [session_rtf(cfg, args.seconds) for _ in range(args.repeats)]
    rtf = statistics.median(rtfs)
    print(f"  bearing_sim_ros  : {rtf:7.1f}x real time  (median of {args.repeats} x "
          f"{args.seconds:g} s; runs {', '.join(f'{r:.1f}' for r in rtfs)})")
    naive = naive_rtf(cfg, args.naive_seconds)
    print(f"  naive solve_ivp  : {naive:9.3f}x real time  (RK45, numpy rhs, max_step 5 us, "
          f"{args.naive_seconds:g} s)")
    print(f"  speed-up         : {rtf / naive:7.0f}x")
    print_profile(cfg, args.seconds)
    rec_rate, mb = recording_rate(cfg, args.seconds)
    print(f"  with --record    : {rec_rate:7.1f}x real time  ({rec_rate / rtf:.2f} of the plain "
          f"rate; {mb:.2f} MB per simulated s, compression {cfg.rig.record_compression})")
    print(f"  accuracy         : {accuracy(cfg):.2e} relative RMS vs half step "
          "(worst of right accel/velocity/displacement/force)")
    with tempfile.TemporaryDirectory() as cold:
        t_cold = startup(cold)
        t_warm = startup(cold)
    print(f"  start-up to first block: {t_cold:.1f} s cold cache, {t_warm:.1f} s warm")


if __name__ == "__main__":
    main()
