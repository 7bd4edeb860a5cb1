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
from .physics.kinematics import characteristic_frequencies, frequency_ratios
from .physics.params import ParameterError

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


def cmd_simulate(args) -> int:
    from .simulation import Session

    cfg = _config(args)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise CliError(f"--duration {args.duration!r}: must be a time > 0 s")
    if args.out is None and args.plot is None:
        raise CliError("nothing to write: give --out run.npz and/or --plot fig.png")
    for target in (args.out, args.plot):
        if target is not None and not Path(target).resolve().parent.is_dir():
            raise CliError(f"cannot write {target!r}: its directory does not exist")
    session = Session(cfg)
    total = int(round(args.duration * cfg.sampling.rate))
    if total < 1:
        raise CliError(f"--duration {args.duration!r}: shorter than one sample")
    from tqdm import tqdm

    parts: dict[str, list[np.ndarray]] = {}
    started = time.perf_counter()
    with tqdm(total=total, unit_scale=1.0 / cfg.sampling.rate, disable=args.quiet,
              bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated "
                         "[{elapsed}<{remaining}]", file=sys.stderr) as bar:
        for block in session.run(args.duration):
            for name, arr in block.channels.items():
                parts.setdefault(name, []).append(arr)
            parts.setdefault("t", []).append(block.t)
            bar.update(block.n)
    wall = time.perf_counter() - started
    data = {name: np.concatenate(arrs) for name, arrs in parts.items()}
    if not args.quiet:
        print(f"simulated {args.duration:g} s in {wall:.2f} s "
              f"({args.duration / wall:.1f}x real time)", file=sys.stderr)
    if args.out:
        config_yaml = cfg.to_yaml()

        def write_npz(tmp: Path):
            with open(tmp, "wb") as fh:
                np.savez(fh, **data, config=np.array(config_yaml),
                         version=np.array(__version__))

        _write_atomic(Path(args.out), write_npz)
        print(f"wrote {args.out}", file=sys.stderr)
    if args.plot:
        from .plot import figure3

        _write_atomic(Path(args.plot), lambda tmp: figure3(data, cfg, session.ground_truth(),
                                                           tmp))
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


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
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)
    return parser


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ConfigError, ParameterError) as exc:
        print(f"bearing-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bearing-sim: interrupted; nothing written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
