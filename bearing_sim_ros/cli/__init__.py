"""Room ``cli``: ``bearing-sim``, the offline rig, no ROS runtime needed.

One module per command family: ``simulate`` (``frequencies``, ``simulate``),
``regenerate``, ``benchmarks`` (``benchmark-detector``, ``benchmark-diagnosability``)
and ``dataset``; ``common`` holds what they share. This module builds the parser
and runs a command (:func:`main`; the console script is :func:`script`).

May import: every room but ``ros``. Each command imports what it needs when it
runs, so ``bearing-sim frequencies`` loads no simulation.
"""

from __future__ import annotations

import argparse
import logging
import sys

from .. import __version__
from ..rig.config import ConfigError
from ..physics.params import ParameterError
from ..rig.session import IntegratorError

from .benchmarks import cmd_benchmark_detector, cmd_benchmark_diagnosability
from .common import CliError
from .dataset import _engine_options, cmd_dataset, cmd_dataset_check, cmd_dataset_export
from .regenerate import cmd_regenerate
from .sim2real import cmd_benchmark_sim2real, cmd_benchmark_tasks, cmd_calibrate
from .simulate import cmd_frequencies, cmd_simulate


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bearing-sim", description="Offline virtual bearing test rig (no ROS needed).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p):
        p.add_argument("--config", "-c", metavar="F",
                       help="ROS params YAML (default: built-in defaults)")
        p.add_argument("--set", nargs="+", action="append", metavar="KEY=VALUE",
                       help="override dotted keys, e.g. --set fault.diameter=1e-3 "
                            "speed.initial=200 (repeatable)")

    p = sub.add_parser("frequencies", help="characteristic frequencies (Table 1, corrected)")
    common(p)
    p.add_argument("--speed", type=float, help="shaft speed in rad/s (default speed.initial)")
    p.set_defaults(func=cmd_frequencies)

    p = sub.add_parser("simulate", help="run faster than real time and write the signals")
    common(p)
    p.add_argument("--duration", "-d", type=float, required=True, metavar="S",
                   help="simulated time in seconds")
    p.add_argument("--sample-rate", type=int, metavar="HZ",
                   help="output sample rate (overrides sampling.rate)")
    p.add_argument("--out", "-o", metavar="run.npz", help="write all channels to NPZ")
    p.add_argument("--plot", metavar="fig.png",
                   help="the paper's Fig. 3 analogue with the envelope spectrum")
    p.add_argument("--scenario", metavar="F", help="scenario file of timed events "
                   "(overrides the config's scenario key)")
    p.add_argument("--record", metavar="BAG_DIR",
                   help="record every topic of the live node into a new rosbag2 directory")
    p.add_argument("--rrd", metavar="FILE", help="save the rerun dashboard to an .rrd file")
    p.add_argument("--rerun", choices=("serve", "connect"),
                   help="serve the dashboard on 127.0.0.1 (kept up after the run until "
                        "Ctrl-C), or push it to a running viewer")
    p.add_argument("--rerun-target", metavar="URL", help="viewer URL for --rerun connect")
    p.add_argument("--rerun-port", type=int, default=9876, metavar="PORT")
    p.add_argument("--rerun-web-port", type=int, default=0, metavar="PORT",
                   help="with --rerun serve: also serve the web viewer on 127.0.0.1:PORT")
    p.add_argument("--rerun-decimation", type=int, default=8, metavar="N",
                   help="send every N-th sample to rerun after anti-aliasing (1 = full rate)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("benchmark-detector",
                       help="score a fault detector over faults, sizes, speeds and noise")
    common(p)
    p.add_argument("--detector", metavar="MODULE:CLASS",
                   help="your detector class (default: the reference envelope detector)")
    p.add_argument("--real", metavar="DIR",
                   help="also score it on the real CWRU .mat records in DIR (by their "
                        "published names), beside the rig's realistic grid")
    p.add_argument("--real-only", action="store_true",
                   help="with --real: the real records alone, no rig grid")
    p.add_argument("--seconds", type=float, default=4.0, help="length of each run (s)")
    p.add_argument("--onset", type=float, default=1.5, help="fault onset in each run (s)")
    p.add_argument("--quick", action="store_true", help="one speed and noise level only")
    p.add_argument("--grid", choices=("paper", "cwru", "realistic"), default="paper",
                   help="sizes and speeds: paper (0.2, 0.5 mm; 200-400 rad/s), cwru "
                        "(0.007-0.021 in; 1797-1730 rpm), or realistic (cwru's, one "
                        "installation per fault and size, the config's own noise: give "
                        "--config config/cwru_realistic_12k.yaml)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", "-j", type=int, metavar="N",
                   help="Dask worker processes (default: one per core; 0 = in this process)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.set_defaults(func=cmd_benchmark_detector)

    p = sub.add_parser("benchmark-diagnosability",
                       help="grade the CWRU grid Y/P/N by three methods, beside the published "
                            "grades (Smith & Randall 2015)")
    common(p)
    p.add_argument("--cases", action="store_true", help="also list every case's grades")
    p.add_argument("--real", metavar="DIR", help="also grade the real CWRU .mat records in DIR "
                   "and print their counts beside the rig's")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", "-j", type=int, metavar="N",
                   help="Dask worker processes (default: one per core; 0 = in this process)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.set_defaults(func=cmd_benchmark_diagnosability)

    p = sub.add_parser("dataset", help="generate a labelled dataset from a design, on Dask")
    p.add_argument("design", metavar="DESIGN.yaml", help="the design file")
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="dataset directory "
                   "(created; a rerun resumes it)")
    _engine_options(p)
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_dataset)

    def window_options(p, required):
        p.add_argument("dataset", metavar="DIR", help="a dataset made by bearing-sim dataset")
        p.add_argument("--windows", type=int, required=required, metavar="N",
                       help="samples per window (1024, 2048, 4096 are the presets)")
        p.add_argument("--hop", type=int, metavar="N", help="samples between windows "
                       "(default: the window's length, no overlap)")
        p.add_argument("--split", metavar="RULE", help="design (default), by_run, "
                       "by_installation[:test=F,val=F], by_condition:KEY=V1,V2, "
                       "by_severity:D1,D2, or leaky_random_windows (for comparison only)")

    p = sub.add_parser("dataset-export", help="a dataset's windows as Parquet shards "
                       "(also: bearing-sim dataset export DIR ...)")
    window_options(p, True)
    p.add_argument("--format", default="parquet", help="parquet")
    p.add_argument("--out", "-o", required=True, metavar="DIR", help="a new directory")
    p.add_argument("--channels", nargs="+", default=["right/accel.y"], metavar="NAME",
                   help="channels by name, e.g. right/accel.y left/accel.y shaft/speed")
    p.add_argument("--normalise", default="none", help="none, 0-1, -1-1 or mean-std")
    p.add_argument("--transform", default="none", help="none, fft, envelope or order")
    p.add_argument("--quiet", "-q", action="store_true")
    p.set_defaults(func=cmd_dataset_export)

    p = sub.add_parser("dataset-check", help="audit a dataset's splits for leaks "
                       "(also: bearing-sim dataset check DIR)")
    window_options(p, False)
    p.set_defaults(func=cmd_dataset_check)

    p = sub.add_parser("calibrate", help="calibrate the realistic preset against real records")
    p.add_argument("recordings", nargs="+", metavar="RECORDING",
                   help="CWRU .mat files by their published names, or directories of them")
    p.add_argument("--base", metavar="F", help="the preset to start from "
                   "(default: the shipped config/cwru_realistic_12k.yaml)")
    p.add_argument("--out", "-o", required=True, metavar="PRESET.yaml")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("benchmark-sim2real",
                       help="train on the rig's dataset, score on held-out rig runs and real records")
    p.add_argument("--design", required=True, metavar="DESIGN.yaml",
                   help="e.g. designs/sim2real_cwru_12k.yaml")
    p.add_argument("--real", required=True, metavar="DIR", help="real CWRU .mat records")
    p.add_argument("--out", "-o", metavar="DIR",
                   help="the dataset's directory (default data/sim2real_<design>; reused)")
    p.add_argument("--no-anchor", action="store_true",
                   help="skip the real-on-real anchor (trained on one size, scored on the other)")
    p.add_argument("--verbose", "-v", action="store_true", help="list the real records missed")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.add_argument("--seeds", type=int, default=1, metavar="K",
                   help="also make the design with its seed + 1 ... + K - 1 (datasets OUT_seedN) "
                        "and print each pipeline's rates over the K seeds (default 1)")
    _engine_options(p)
    p.set_defaults(func=cmd_benchmark_sim2real)

    p = sub.add_parser("benchmark-tasks", help="the standard tasks' baseline scores "
                       "(cross-speed, cross-installation, noise sweep, variable speed, sim2real)")
    p.add_argument("--task", nargs="+", metavar="NAME",
                   help="cross_speed, cross_installation, noise_sweep, variable_speed, sim2real "
                        "(default: all)")
    p.add_argument("--real", metavar="DIR", help="real CWRU records for the sim2real task")
    p.add_argument("--out", "-o", metavar="DIR",
                   help="where the tasks' datasets go (default data/; reused)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    _engine_options(p)
    p.set_defaults(func=cmd_benchmark_tasks)

    p = sub.add_parser("regenerate", help="re-run a recording from its embedded config")
    p.add_argument("bag", metavar="DIR", help="a recording of this rig")
    p.add_argument("out", metavar="OUT", help="the new bag directory")
    p.set_defaults(func=cmd_regenerate)
    return parser


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) >= 2 and argv[0] == "dataset" and argv[1] in ("export", "check"):
        argv = [f"dataset-{argv[1]}"] + argv[2:]        # bearing-sim dataset export DIR ...
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ConfigError, ParameterError, IntegratorError) as exc:
        print(f"bearing-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bearing-sim: interrupted; nothing written", file=sys.stderr)
        return 130


def script() -> int:
    """Console script ``bearing-sim``: :func:`main`, then a quick exit.

    The process ends right after: freezing the garbage collector first spares the
    interpreter's last collections over numba's and numpy's objects, about 0.1 s
    of a ``simulate --out`` that takes 1 s. Files are closed and atexit handlers
    still run; :func:`main` itself (called in-process by tests) never freezes.
    """
    code = main()
    import gc

    gc.freeze()
    return code

