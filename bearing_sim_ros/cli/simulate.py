"""``bearing-sim frequencies`` and ``bearing-sim simulate``: the rig run offline."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..physics.kinematics import characteristic_frequencies, frequency_ratios
from ..rig.session import IntegratorError
from .common import CliError, _NotRecording, _config, _open_recorder, _write_atomic, log


LINES = (("f_R", "shaft", "shaft rotation"),
         ("FTF", "ftf", "cage; the paper's 'rolling element' row"),
         ("BPFO", "bpfo", "outer-race defect"),
         ("BPFI", "bpfi", "inner-race defect"),
         ("BSF", "bsf", "ball spin"),
         ("2xBSF", "two_bsf", "ball defect"))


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


def cmd_simulate(args) -> int:
    from ..rig.frontend import Rig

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
        from ..io.recorder import RecorderError, check_record_path

        try:
            check_record_path(args.record)
        except RecorderError as exc:
            raise CliError(str(exc)) from None
    scenario = None
    path = args.scenario or cfg.rig.scenario
    if path:
        from ..rig.scenario import load_scenario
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
        from ..datasets.writers import ChannelSpool, NpzWriter
        from ..rig.session import CHANNEL_COLUMNS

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
        from ..io.recorder import RecorderError
    else:
        RecorderError = _NotRecording

    if viewers:
        from ..io.rerun_sink import RerunError as ViewerGone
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
    from ..io.rerun_sink import RerunError, RerunSink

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
        from ..dsp.plot import figure3

        if args.out:
            with np.load(args.out) as z:
                data = {name: z[name] for name in ("t", "right/velocity")}
        else:
            out.finish()
            data = {name: out.load(name) for name in out.channels}
        _write_atomic(Path(args.plot), lambda tmp: figure3(data, cfg, session.ground_truth(),
                                                           tmp))
        print(f"wrote {args.plot}", file=sys.stderr)
