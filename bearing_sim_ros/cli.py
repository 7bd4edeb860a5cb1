"""``bearing-sim``: the offline rig, no ROS runtime needed.

Subcommands:
    frequencies   the characteristic frequencies of the configured bearing
    simulate      run the session faster than real time and write NPZ / plot
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .config import ConfigError, load_config, parse_overrides
from .scenario import ScenarioError
from .physics.kinematics import characteristic_frequencies, frequency_ratios
from .physics.params import ParameterError
from .simulation import IntegratorError

log = logging.getLogger("bearing_sim_ros.cli")

LINES = (("f_R", "shaft", "shaft rotation"),
         ("FTF", "ftf", "cage; the paper's 'rolling element' row"),
         ("BPFO", "bpfo", "outer-race defect"),
         ("BPFI", "bpfi", "inner-race defect"),
         ("BSF", "bsf", "ball spin"),
         ("2xBSF", "two_bsf", "ball defect"))


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _config(args):
    overrides = parse_overrides([item for group in (args.set or []) for item in group])
    if getattr(args, "sample_rate", None):
        overrides["sampling.rate"] = args.sample_rate
    return load_config(args.config, overrides)


def cmd_frequencies(args) -> int:
    cfg = _config(args)
    b = cfg.bearing
    speed = cfg.speed.initial if args.speed is None else args.speed
    if not (math.isfinite(speed) and speed >= 0):
        raise CliError(f"--speed {speed!r}: must be a finite speed >= 0 rad/s")
    ratios = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count, b.contact_angle)
    hz = characteristic_frequencies(speed, b.pitch_diameter, b.ball_diameter, b.ball_count,
                                    b.contact_angle)
    print(f"bearing: D = {b.pitch_diameter * 1e3:.3f} mm, d = {b.ball_diameter * 1e3:.3f} mm,"
          f" N_b = {b.ball_count}, contact angle = {math.degrees(b.contact_angle):.2f} deg")
    print(f"speed:   {speed:.3f} rad/s = {speed * 60 / (2 * math.pi):.1f} rpm"
          f" (f_R = {hz.shaft:.3f} Hz)")
    print()
    print(f"{'line':<6} {'x f_R':>8} {'Hz':>10}   meaning")
    r, h = ratios.as_dict(), hz.as_dict()
    for label, key, meaning in LINES:
        print(f"{label:<6} {r[key]:>8.4f} {h[key]:>10.3f}   {meaning}")
    return 0


def _write_atomic(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename onto ``path``; no partial file is ever left."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise CliError(f"cannot write {str(path)!r}: directory {str(path.parent)!r} does not "
                       "exist")
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")   # keeps the format suffix
    try:
        write(tmp)
        tmp.replace(path)
    except OSError as exc:
        raise CliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def _open_recorder(path, cfg, source, node="/bearing_sim", start_sample=0, scenario=None):
    from .io.recorder import (BagRecorder, RecorderError, RecordingSink, recording_metadata,
                              static_messages)

    c = cfg.rig
    try:
        recorder = BagRecorder(path, recording_metadata(
            cfg, source=source, node=node, start_sample=start_sample,
            scenario=scenario.text if scenario is not None else ""),
                               chunk_size=c.record_chunk_size, compression=c.record_compression,
                               max_bytes=c.record_max_bytes, max_duration=c.record_max_duration,
                               static=static_messages(cfg, start_sample / cfg.sampling.rate))
    except RecorderError as exc:
        raise CliError(str(exc)) from None
    return RecordingSink(recorder, node=node, min_free_bytes=c.record_min_free_bytes)


class _NotRecording(Exception):
    """Stands for RecorderError where nothing records (the recorder stays unimported), and
    for RerunError where nothing views."""


def cmd_simulate(args) -> int:
    from .rig import Rig

    cfg = _config(args)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise CliError(f"--duration {args.duration!r}: must be a time > 0 s")
    if args.out is None and args.plot is None and args.record is None and \
            args.rrd is None and args.rerun is None:
        raise CliError("nothing to write: give --out run.npz, --plot fig.png, --record BAG_DIR,"
                       " --rrd FILE and/or --rerun serve")
    for target in (args.out, args.plot, args.rrd):
        if target is not None and not Path(target).resolve().parent.is_dir():
            raise CliError(f"cannot write {target!r}: its directory does not exist")
    if args.record:
        from .io.recorder import RecorderError, check_record_path

        try:
            check_record_path(args.record)
        except RecorderError as exc:
            raise CliError(str(exc)) from None
    scenario = None
    path = args.scenario or cfg.rig.scenario
    if path:
        from .scenario import load_scenario
        scenario = load_scenario(path)
    rig = Rig(cfg, scenario=scenario)
    session = rig.session
    for text in session.unloaded_faults():
        log.warning(text)
    # Whole blocks, as the live node streams them, so a recording matches it message for
    # message.
    n = cfg.sampling.block_size
    n_blocks = max(1, math.ceil(round(args.duration * cfg.sampling.rate, 6) / n))
    sink = _open_recorder(args.record, cfg, "cli", scenario=scenario) if args.record else None
    viewers = _open_rerun(args, cfg)
    for v in viewers:
        rig.listeners.append(v.on_event)
    # --out goes block by block straight into the NPZ; --plot alone spools to disk. Memory
    # stays one block whatever the duration.
    out = None
    if args.out is not None or args.plot is not None:
        from .datasets.writers import ChannelSpool, NpzWriter
        from .simulation import CHANNEL_COLUMNS

        try:
            out = (NpzWriter(args.out, n_blocks * n, CHANNEL_COLUMNS) if args.out else
                   ChannelSpool(Path(args.plot).resolve().parent, n_blocks * n,
                                tuple(CHANNEL_COLUMNS)))
        except OSError as exc:
            raise CliError(f"cannot write {args.out or args.plot!r}: {exc.strerror or exc}") \
                from None
    try:
        _run_blocks(args, cfg, rig, n_blocks, sink, viewers, out)
        if out is not None:
            _write_outputs(args, cfg, session, out)
    finally:
        if out is not None:
            out.discard()
    served = [v for v in viewers if v.mode == "serve"]
    if served:
        _serve_until_interrupted(served)
    return 0


def _run_blocks(args, cfg, rig, n_blocks, sink, viewers, spool) -> None:
    """Step the rig ``n_blocks`` times into every sink, then close the sinks."""
    from tqdm import tqdm

    if sink is not None:
        from .io.recorder import RecorderError
    else:
        RecorderError = _NotRecording

    if viewers:
        from .io.rerun_sink import RerunError as ViewerGone
    else:
        ViewerGone = _NotRecording
    session = rig.session
    n = cfg.sampling.block_size
    need_messages = sink is not None        # the viewers and the spool read the block itself
    started = time.perf_counter()
    try:
        with tqdm(total=n_blocks * n, unit_scale=1.0 / cfg.sampling.rate, disable=args.quiet,
                  bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated "
                             "[{elapsed}<{remaining}]", file=sys.stderr) as bar:
            for _ in range(n_blocks):
                block, messages = rig.step(messages=need_messages)
                if sink is not None:
                    sink.write(block, messages)
                for v in list(viewers):
                    try:
                        v.set_truth(session.ground_truth())
                        v.write(block, messages)
                    except ViewerGone as exc:       # a view: the run goes on without it
                        print(f"rerun: {exc}; the simulation goes on without it",
                              file=sys.stderr)
                        viewers.remove(v)
                        v.close()
                if spool is not None:
                    spool.append({**block.channels, "t": block.t})
                bar.update(block.n)
    except KeyboardInterrupt:
        for v in viewers:
            v.close()
        if sink is not None:
            sink.close()
            print(f"bearing-sim: interrupted; recording {args.record} finalised with the "
                  f"{session.time:.2f} s simulated", file=sys.stderr)
        raise
    except RecorderError as exc:
        for v in viewers:
            v.close()
        kept = ""
        if sink is not None:
            try:
                sink.close()        # finalise what was written (a full disk may refuse)
                kept = f"; {args.record} finalised with the {session.time:.2f} s before it"
            except RecorderError:
                pass
        raise CliError(f"{exc}{kept}") from None
    except IntegratorError as exc:
        for v in viewers:
            v.close()
        kept = ""
        if sink is not None:
            sink.close()
            kept = f"; recording {args.record} finalised with the {session.time:.2f} s before it"
        raise CliError(f"{exc}{kept}") from None
    wall = time.perf_counter() - started
    simulated = n_blocks * n / cfg.sampling.rate
    if sink is not None:
        try:
            sink.close()
        except RecorderError as exc:
            raise CliError(str(exc)) from None
    if not args.quiet:
        print(f"simulated {simulated:g} s in {wall:.2f} s ({simulated / wall:.1f}x real time)",
              file=sys.stderr)
        if sink is not None:
            size = sum(p.stat().st_size for p in Path(args.record).iterdir())
            print(f"wrote {args.record} ({sum(sink.recorder.counts.values())} messages, "
                  f"{size / 1e6:.1f} MB)", file=sys.stderr)
    for v in viewers:
        v.flush()
        if v.mode != "serve":
            v.close()
            if v.mode == "save":
                print(f"wrote {v.path}", file=sys.stderr)


def _open_rerun(args, cfg):
    if not (args.rrd or args.rerun):
        return []                      # and rerun, scipy.signal and the dashboard stay unloaded
    from .io.rerun_sink import RerunError, RerunSink

    viewers = []
    try:
        if args.rrd:
            viewers.append(RerunSink(cfg, "save", args.rrd, decimation=args.rerun_decimation))
        if args.rerun:
            viewers.append(RerunSink(cfg, args.rerun, args.rerun_target or "",
                                     port=args.rerun_port, web_port=args.rerun_web_port,
                                     decimation=args.rerun_decimation))
    except RerunError as exc:
        for v in viewers:
            v.close()
        raise CliError(str(exc)) from None
    for v in viewers:
        if v.mode == "serve":
            print(f"rerun: serving on {v.url} (bound to 127.0.0.1); view with "
                  f"`rerun --connect {v.url}`" + (f" or open {v.web_url}" if v.web_url else ""),
                  file=sys.stderr)
    return viewers


def _serve_until_interrupted(viewers) -> None:
    print("rerun: simulation done; still serving, Ctrl-C to stop", file=sys.stderr)
    try:
        while not any(v.server_died for v in viewers):
            time.sleep(0.5)
        print(f"rerun: {next(v.server_died for v in viewers if v.server_died)}",
              file=sys.stderr)
    except KeyboardInterrupt:
        pass
    finally:
        for v in viewers:
            v.close()


def _write_outputs(args, cfg, session, out) -> None:
    """Finish --out (the NPZ written block by block) and draw --plot (from it, or the spool)."""
    if args.out:
        try:
            out.finish({"config": np.array(cfg.to_yaml()), "version": np.array(__version__)})
        except OSError as exc:
            raise CliError(f"cannot write {args.out!r}: {exc.strerror or exc}") from None
        print(f"wrote {args.out}", file=sys.stderr)
    if args.plot:
        from .plot import figure3

        if args.out:
            with np.load(args.out) as z:
                data = {name: z[name] for name in ("t", "right/velocity")}
        else:
            out.finish()
            data = {name: out.load(name) for name in out.channels}
        _write_atomic(Path(args.plot), lambda tmp: figure3(data, cfg, session.ground_truth(),
                                                           tmp))
        print(f"wrote {args.plot}", file=sys.stderr)


def cmd_regenerate(args) -> int:
    """Re-run a recording from its embedded config and events into a new bag."""
    from .config import loads
    from .io.bag import BagError, open_bag
    from .io.recorder import RecorderError, check_record_path
    from .rig import Rig, replay

    try:
        bag = open_bag(args.bag)
        first_topic = None
        first_log = None
        blocks = 0          # blocks recorded: messages on the first full-rate topic
        for m in bag.messages():
            if m.type == "std_msgs/msg/Float64MultiArray":
                if first_topic is None:
                    first_topic, first_log = m.topic, m.log_time
                blocks += m.topic == first_topic
    except BagError as exc:
        raise CliError(str(exc)) from None
    for line in bag.damage:
        print(f"bearing-sim: warning: {line}", file=sys.stderr)
    meta = bag.metadata
    if "config" not in meta:
        raise CliError(f"{args.bag}: no bearing_sim metadata record; not a recording of this rig")
    cfg = loads(meta["config"], source=f"{args.bag} (embedded config)")
    if meta.get("version") != __version__:
        print(f"bearing-sim: warning: recorded with bearing_sim_ros {meta.get('version')}, "
              f"regenerating with {__version__}", file=sys.stderr)
    if bag.cut:
        print(f"bearing-sim: warning: {bag.cut}; regenerating the {blocks} complete blocks",
              file=sys.stderr)
    n = cfg.sampling.block_size
    start = _recorded_start(args.bag, meta, cfg, first_log)
    total = start // n + blocks
    events = _recorded_events(args.bag, bag.events, total * n)
    try:
        check_record_path(args.out)
    except RecorderError as exc:
        raise CliError(str(exc)) from None
    node = meta.get("node", "/bearing_sim")
    scenario = None
    if meta.get("scenario"):
        from .scenario import loads_scenario
        scenario = loads_scenario(meta["scenario"], source=f"{args.bag} (embedded scenario)")
    rig = Rig(cfg, hardware_id=node, scenario=scenario)
    sink = _open_recorder(args.out, cfg, "regenerate", node=node, start_sample=start,
                          scenario=scenario)
    rig.listeners.append(sink.on_event)

    def on_block(block, messages):
        if block.start >= start:
            sink.write(block, messages)

    try:
        replay(rig, events, total, on_block)
    except (ValueError, KeyError, TypeError, ParameterError) as exc:
        sink.close()
        raise CliError(f"{args.bag}: a recorded event cannot be applied ({exc}); the events "
                       f"are damaged. {args.out} holds the blocks before it") from None
    sink.close()
    print(f"regenerated {blocks} blocks ({blocks * n / cfg.sampling.rate:g} s) from "
          f"{args.bag} into {args.out}", file=sys.stderr)
    return 0


def _recorded_start(bag, meta: dict, cfg, first_log) -> int:
    """The recording's first sample, checked against its first block's log time."""
    text = meta.get("start_sample", "0")
    try:
        start = int(text)
    except ValueError:
        start = -1
    block_s = cfg.sampling.block_size / cfg.sampling.rate
    if start < 0 or (first_log is not None and
                     abs(start / cfg.sampling.rate - first_log * 1e-9) > 1.5 * block_s):
        seen = f" (its first block is at {first_log * 1e-9:.3f} s)" if first_log is not None else ""
        raise CliError(f"{bag}: start_sample = {text[:40]!r} in the bearing_sim metadata is "
                       f"damaged{seen}; expected the sample of the first recorded block")
    return start


def _recorded_events(bag, events: list[dict], last_sample: int) -> list[dict]:
    """The recorded events, each checked for the fields replay needs."""
    from .rig import EVENT_KINDS

    out = []
    for i, e in enumerate(events):
        try:
            sample = int(e.get("sample", ""))
        except ValueError:
            sample = -1
        if not (0 <= sample <= last_sample) or e.get("kind") not in EVENT_KINDS:
            raise CliError(f"{bag}: recorded event {i} is damaged ({str(e)[:120]}); expected a "
                           f"sample in 0..{last_sample} and a kind in {', '.join(EVENT_KINDS)}")
        out.append(e)
    return out


def cmd_benchmark_detector(args) -> int:
    from .detector_bench import main_benchmark

    cfg = _config(args)
    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers {args.workers}: must be >= 0 (0 = in this process)")
    if not (args.seconds > args.onset + 1.0 and args.onset >= 1.0):
        raise CliError(f"--seconds {args.seconds:g} / --onset {args.onset:g}: need onset >= 1 s "
                       "(a healthy window first) and seconds > onset + 1 s")
    try:
        main_benchmark(cfg, args.detector, args.seconds, args.onset, args.quick, sys.stdout,
                       workers=args.workers, scheduler=args.scheduler, grid=args.grid)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    return 0


def cmd_benchmark_diagnosability(args) -> int:
    """Grade the CWRU grid on a (realistic) preset as Smith & Randall graded CWRU's records."""
    from .diagnosability.benchmark import main as diagnosability

    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers {args.workers}: must be >= 0 (0 = in this process)")
    if not args.config:
        # The preset beside the source (a checkout or pip install -e .), or in a ROS
        # install's share directory.
        import os
        here = Path(__file__).resolve().parent.parent / "config"
        shares = [Path(p) / "share" / "bearing_sim_ros" / "config"
                  for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        found = [d / "cwru_realistic_12k.yaml" for d in (here, *shares)
                 if (d / "cwru_realistic_12k.yaml").is_file()]
        if not found:
            raise CliError("no --config given and config/cwru_realistic_12k.yaml not found: "
                           "give --config F")
        args.config = str(found[0])
    cfg = _config(args)
    diagnosability(cfg, sys.stdout, workers=args.workers, scheduler=args.scheduler,
                   cases=args.cases)
    return 0


def cmd_dataset(args) -> int:
    """Run a dataset design on Dask; exit 1 if any run failed (the manifest says which)."""
    from .datasets.design import load_design
    from .datasets.engine import EngineError, run_design

    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers {args.workers}: must be >= 1")
    design = load_design(args.design)          # DesignError: one line, exit 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {args.out!r}: exists and is not a directory")
    if not out.resolve().parent.is_dir():
        raise CliError(f"--out {args.out!r}: its parent directory does not exist")
    try:
        summary = run_design(design, out, workers=args.workers, scheduler=args.scheduler,
                             progress=not args.quiet)
    except EngineError as exc:
        raise CliError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"bearing-sim: interrupted; the finished runs are kept in {out} (the manifest "
              "marks the rest pending); run the same command to resume", file=sys.stderr)
        return 130
    print(f"{summary.runs} runs in {out}: {summary.ok} ok, {summary.failed} failed, "
          f"{summary.skipped} already there; {summary.simulated:g} s simulated in "
          f"{summary.wall:.1f} s ({summary.rate:.1f} simulated s per wall s"
          + (f", {summary.workers} workers)" if summary.workers else ")"), file=sys.stderr)
    if summary.failed:
        print(f"bearing-sim: {summary.failed} runs failed; see the error column of "
              f"{out / 'manifest.csv'}", file=sys.stderr)
        return 1
    return 0


def _engine_options(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", "-j", type=int, metavar="N",
                   help="local Dask worker processes (default: one per core)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a LocalCluster on 127.0.0.1)")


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

    p = sub.add_parser("regenerate", help="re-run a recording from its embedded config")
    p.add_argument("bag", metavar="DIR", help="a recording of this rig")
    p.add_argument("out", metavar="OUT", help="the new bag directory")
    p.set_defaults(func=cmd_regenerate)
    return parser


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    parser = build_parser()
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


if __name__ == "__main__":
    sys.exit(script())
