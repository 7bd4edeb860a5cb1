"""``bearing-sim benchmark-detector`` and ``benchmark-diagnosability``."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import CliError, _config


def cmd_benchmark_detector(args) -> int:
    from ..diagnosis.detector_bench import main_benchmark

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
    from ..diagnosis.diagnosability.benchmark import main as diagnosability

    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers {args.workers}: must be >= 0 (0 = in this process)")
    if not args.config:
        # The preset beside the source (a checkout or pip install -e .), or in a ROS
        # install's share directory.
        import os
        here = Path(__file__).resolve().parents[2] / "config"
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
