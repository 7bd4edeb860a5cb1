"""``bearing-sim dataset``: a design run on Dask."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import CliError


def cmd_dataset(args) -> int:
    """Run a dataset design on Dask; exit 1 if any run failed (the manifest says which)."""
    from ..datasets.design import load_design
    from ..datasets.engine import EngineError, run_design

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
