"""``bearing-sim benchmark-detector`` and ``benchmark-diagnosability``."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import CliError, _config


def _preset(name: str) -> str:
    """A shipped preset: beside the source (a checkout or pip install -e .), or in a ROS
    install's share directory."""
    import os
    here = Path(__file__).resolve().parents[2] / "config"
    shares = [Path(p) / "share" / "bearing_sim_ros" / "config"
              for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    found = [d / name for d in (here, *shares) if (d / name).is_file()]
    if not found:
        raise CliError(f"no --config given and config/{name} not found: give --config F")
    return str(found[0])


def cmd_benchmark_detector(args) -> int:
    from ..diagnosis.detector_bench import load_detector, main_benchmark

    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers {args.workers}: must be >= 0 (0 = in this process)")
    if not (args.seconds > args.onset + 1.0 and args.onset >= 1.0):
        raise CliError(f"--seconds {args.seconds:g} / --onset {args.onset:g}: need onset >= 1 s "
                       "(a healthy window first) and seconds > onset + 1 s")
    real = None
    if args.real:
        from ..diagnosis.real_bench import run_records
        from ..io.recordings import RecordingError, read_directory

        try:
            records, skipped = read_directory(args.real)
            factory = load_detector(args.detector)
        except (RecordingError, ValueError) as exc:
            raise CliError(str(exc)) from None
        for line in skipped:
            print(f"bearing-sim: skipped {line}", file=sys.stderr)
        for r in records:
            if r.note:
                print(f"bearing-sim: {r.path}: {r.note}", file=sys.stderr)
        real = run_records(records, factory)
        if not args.config:            # the rig beside them: its realistic CWRU grid
            args.config = _preset("cwru_realistic_12k.yaml")
            args.grid = "realistic"
    cfg = _config(args)
    try:
        rig = None if (real is not None and args.real_only) else main_benchmark(
            cfg, args.detector, args.seconds, args.onset, args.quick,
            sys.stdout if real is None else None, workers=args.workers,
            scheduler=args.scheduler, grid=args.grid)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if real is not None:
        from ..diagnosis.real_bench import format_comparison

        print(format_comparison(real, rig, args.detector or ""))
    return 0


def cmd_benchmark_diagnosability(args) -> int:
    """Grade the CWRU grid on a (realistic) preset as Smith & Randall graded CWRU's records."""
    from ..diagnosis.diagnosability.benchmark import main as diagnosability

    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers {args.workers}: must be >= 0 (0 = in this process)")
    if not args.config:
        args.config = _preset("cwru_realistic_12k.yaml")
    cfg = _config(args)
    real = None
    if args.real:
        from ..diagnosis.diagnosability.real import grade_records
        from ..io.recordings import RecordingError, read_directory

        try:
            records, skipped = read_directory(args.real)
        except RecordingError as exc:
            raise CliError(str(exc)) from None
        for line in skipped:
            print(f"bearing-sim: skipped {line}", file=sys.stderr)
        real = grade_records(records)
    rig = diagnosability(cfg, sys.stdout, workers=args.workers, scheduler=args.scheduler,
                         cases=args.cases)
    if real is not None:
        from ..diagnosis.diagnosability.real import format_beside

        print()
        print(format_beside(rig, real, args.real))
    return 0
